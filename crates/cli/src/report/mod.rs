//! The main job: fly the paper's scenarios, draw the paper's figures from our runs, and write a
//! summary that puts our figures beside the paper's statements ([`Check`]).
//!
//! Modules: [`panels`] (the time-series panels the figures share), [`paper`] (Fig. 4, 7, 8,
//! 11-12 and the attitude loop), [`latency`] (landing through a camera pipeline's latency,
//! with and without the delay compensation), [`avoidance`] (Fig. 5-6 and the collision scenarios, each flown
//! with and without the repulsion), [`vision`] (vision in the loop).

pub mod avoidance;
pub mod latency;
pub mod panels;
pub mod paper;
pub mod vision;

pub use panels::position_velocity_panels;
pub use paper::attitude_sweep;
pub use vision::vision_figure;

use crate::exit::CliError;
use crate::run_folder;
use ofio::output::write_atomic;
use ofsim::log::LogRow;
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// How our figure stands against the paper's statement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Our figure shows what the paper says.
    Agrees,
    /// It does not.
    Disagrees,
    /// The scenario cannot show it (an avoidance scenario that collides with nothing without
    /// the repulsion: the repulsion had nothing to prevent).
    NotTested,
}

/// One line of the summary table.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Scenario / figure.
    pub what: String,
    /// The paper's statement.
    pub paper: String,
    /// Our figure.
    pub ours: String,
    /// How it stands.
    pub verdict: Verdict,
}

impl Check {
    /// True unless our figure disagrees with the paper (a check that cannot test its statement
    /// does not fail the report).
    pub fn passes(&self) -> bool {
        self.verdict != Verdict::Disagrees
    }
}

/// `Agrees` when `ok`, `Disagrees` otherwise.
fn verdict(ok: bool) -> Verdict {
    if ok {
        Verdict::Agrees
    } else {
        Verdict::Disagrees
    }
}

/// Fly one scenario with a log; write its run's files into `dir` (inside the report being
/// built).
pub fn fly_and_write(sc: &Scenario, dir: &Path) -> Result<(Summary, Vec<LogRow>), CliError> {
    let run = avoidance::truth(sc)?;
    run_folder::write_into(dir, &run, None)?;
    Ok((run.summary, run.rows))
}

fn fmt_opt(x: Option<f64>, unit: &str) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.3} {unit}"))
}

/// Write the report into `out` (a folder being built) from the scenario files in `scenarios`.
pub fn report(scenarios: &Path, out: &Path, progress: bool) -> Result<Vec<Check>, CliError> {
    let load = |name: &str| Scenario::load(&scenarios.join(format!("{name}.toml")), &[]);
    let mut runs = Vec::new();
    let mut checks = vec![paper::fig4(&load("tracking")?, out, &mut runs)?];
    for (name, stem) in [
        ("avoidance", "avoidance"),
        ("avoidance_on_path", "avoidance_on_path"),
        ("avoidance_collision", "avoidance_collision"),
        ("avoidance_two_obstacles", "avoidance_two_obstacles"),
    ] {
        let c = avoidance::check(&load(name)?, stem, out, &mut runs, &avoidance::truth)?;
        checks.push(c);
    }
    checks.push(paper::fig7(&load("noisy_tracking")?, out, &mut runs)?);
    checks.push(paper::fig11_12(&load("constant_flow")?, out, &mut runs)?);
    checks.push(paper::fig8(&load("fov_domain")?, out, progress)?);
    checks.push(paper::attitude_check(&load("noisy_tracking")?));
    checks.push(latency::check(&load("noisy_tracking")?, out)?);
    for name in [
        "vision_tracking",
        "vision_all_tracking",
        "vision_heading_tracking",
        "vision_avoidance",
    ] {
        checks.push(vision::check(&load(name)?, &out.join(name), &mut runs)?);
    }
    let sc = load("vision_avoidance_collision")?;
    let c = avoidance::check(
        &sc,
        "vision_avoidance_collision",
        out,
        &mut runs,
        &avoidance::vision,
    )?;
    checks.push(c);
    write_summary(out, &checks, &runs)?;
    Ok(checks)
}

/// `summary.md` and `summary.json` of the report.
fn write_summary(out: &Path, checks: &[Check], runs: &[Summary]) -> Result<(), CliError> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# ofuav report: the paper's scenarios on the rigid-body RMAX\n"
    );
    let _ = writeln!(
        md,
        "| scenario | the paper says | we measured | agrees |\n|---|---|---|---|"
    );
    for c in checks {
        let word = match c.verdict {
            Verdict::Agrees => "yes",
            Verdict::Disagrees => "**no**",
            Verdict::NotTested => "not tested: nothing to avoid",
        };
        let _ = writeln!(md, "| {} | {} | {} | {word} |", c.what, c.paper, c.ours);
    }
    let _ = writeln!(
        md,
        "\nAn avoidance scenario agrees when the vehicle collides without the repulsion and not with it, and lands. \
         Figures: fig4_tracking, fig5_* (position, velocity, distance to each obstacle, entries into and exits from B_o), \
         fig6_*_3d(_zoom), fig7_noisy_tracking (the 16 seeds' envelope), fig8_fov_domain, fig11_constant_flow, \
         fig12_constant_flow_velocity (.png and .svg); vision_*/vision_in_the_loop. Each run's log.csv and summary.json \
         (and, flown with vision, vision.csv) are in its folder."
    );
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    // Each run's own provenance (its scenario as flown) is in its folder's summary.json.
    let provenance = serde_json::json!({ "version": ofio::version::version() });
    let doc = serde_json::json!({ "provenance": provenance, "checks": checks, "runs": runs });
    let json = serde_json::to_vec_pretty(&doc).map_err(CliError::output)?;
    write_atomic(&out.join("summary.json"), &json)?;
    Ok(())
}
