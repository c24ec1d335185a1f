//! Landing through a camera pipeline's latency: the `latency_jitter` campaign (latency plus 10
//! ms of jitter) from 0 to 0.15 s, with the controller's delay compensation and without it
//! (`controller.delay.max_age_s = 0`), as a table (`latency.md`, `latency.json`).

use super::{verdict, Check};
use crate::exit::CliError;
use ofio::output::write_atomic;
use ofsim::campaign::{campaign, Plan, Profile, ProfileSummary};
use ofsim::scenario::Scenario;
use ofsim::sweep::Shard;
use std::fmt::Write as _;
use std::path::Path;

/// The latencies of the table, s.
pub const LEVELS_S: [f64; 4] = [0.0, 0.05, 0.1, 0.15];
/// Runs per latency and arm.
pub const RUNS: u64 = 200;

/// One arm's rows, one per latency.
fn arm(sc: &Scenario, compensated: bool) -> Result<Vec<ProfileSummary>, CliError> {
    let mut base = sc.clone();
    let suffix = if compensated {
        ""
    } else {
        base.controller.params.delay.max_age_s = 0.0;
        " --set controller.delay.max_age_s=0"
    };
    let plan = Plan {
        base: &base,
        replay_prefix: format!("ofsim campaign data/scenarios/{}.toml{suffix}", sc.name),
        runs: RUNS,
        shard: Shard::ALL,
    };
    LEVELS_S
        .iter()
        .map(|&level| {
            campaign(
                &plan,
                Profile::LatencyJitter,
                level,
                &|run_sc| ofsim::sim::run(run_sc, None),
                &|| {},
            )
            .map_err(|e| CliError::refused(e.to_string()))
        })
        .collect()
}

/// Fly both arms on `sc` (the noisy tracking scenario), write the table into `out`, and check
/// issue 15's goals at this sample size: 99 % at 0.1 s, 90 % at 0.15 s, with compensation.
pub fn check(sc: &Scenario, out: &Path) -> Result<Check, CliError> {
    let with = arm(sc, true)?;
    let without = arm(sc, false)?;
    let mut md = String::from(
        "| latency s (+ 10 ms jitter) | land, compensated | worst impact m/s | land, not compensated | worst impact m/s |\n|---|---|---|---|---|\n",
    );
    let impact = |r: &ProfileSummary| {
        r.worst_impact_m_s
            .map_or_else(|| "-".into(), |v| format!("{v:.3}"))
    };
    for (a, b) in with.iter().zip(&without) {
        let _ = writeln!(
            md,
            "| {} | {:.1} % | {} | {:.1} % | {} |",
            a.level,
            100.0 * a.success_rate,
            impact(a),
            100.0 * b.success_rate,
            impact(b)
        );
    }
    write_atomic(&out.join("latency.md"), md.as_bytes())?;
    let json = serde_json::json!({ "runs_per_level": RUNS, "compensated": with, "not_compensated": without });
    let text = serde_json::to_string_pretty(&json).map_err(|e| CliError::refused(e.to_string()))?;
    write_atomic(&out.join("latency.json"), text.as_bytes())?;
    let rate = |rows: &[ProfileSummary], level: f64| {
        rows.iter()
            .find(|r| r.level == level)
            .map_or(0.0, |r| r.success_rate)
    };
    let (w10, w15) = (rate(&with, 0.1), rate(&with, 0.15));
    Ok(Check {
        what: "latency: delay compensation (latency_jitter campaign)".into(),
        paper: "(not in the paper: its measurements are instantaneous)".into(),
        ours: format!(
            "{RUNS} runs a latency: {:.1} % land at 0.1 s + 10 ms jitter, {:.1} % at 0.15 s (without compensation {:.1} %, {:.1} %); latency.md",
            100.0 * w10,
            100.0 * w15,
            100.0 * rate(&without, 0.1),
            100.0 * rate(&without, 0.15)
        ),
        verdict: verdict(w10 >= 0.99 && w15 >= 0.9),
    })
}
