//! Monte Carlo campaigns: `N` seeded runs of a scenario over random starts inside the
//! field-of-view domain and random fault draws, one fault profile at a time, with a summary per
//! profile and the failing runs listed so that each can be replayed by one command.
//!
//! Run `i` of a campaign has the seed `scenario.seed * 1_000_003 + i`; its start and its fault
//! draws come from that seed alone, so `--replay i` flies exactly that run again.

use crate::scenario::Scenario;
use crate::sensors::{rng, Stream};
use crate::sim::{run, ExitStatus, Summary};
use indicatif::{ProgressBar, ProgressStyle};
use rand::Rng;
use rayon::prelude::*;
use serde::Serialize;

/// A fault profile: what it changes, at which level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Name on the command line.
    pub name: &'static str,
    /// What the level means.
    pub level_meaning: &'static str,
    /// The level campaigns use by default.
    pub default_level: f64,
}

/// The profiles.
pub const PROFILES: &[Profile] = &[
    Profile {
        name: "nominal",
        level_meaning: "none (IMU noise 0.002 rad, 0.005 rad/s; the scenario's flow noise)",
        default_level: 0.0,
    },
    Profile {
        name: "frame_drop",
        level_meaning: "probability that a camera frame is lost",
        default_level: 0.3,
    },
    Profile {
        name: "latency",
        level_meaning: "flow and target latency, s",
        default_level: 0.08,
    },
    Profile {
        name: "gyro_bias",
        level_meaning: "gyro bias sigma per axis, rad/s (plus 0.01 rad/s of noise)",
        default_level: 0.02,
    },
    Profile {
        name: "flow_outliers",
        level_meaning: "probability of a Cauchy outlier of scale 0.5 1/s on a flow sample",
        default_level: 0.05,
    },
    Profile {
        name: "target_dropout",
        level_meaning: "probability that the target is missed in a frame",
        default_level: 0.5,
    },
    Profile {
        name: "stuck_flow",
        level_meaning: "time the flow sensor freezes, s",
        default_level: 10.0,
    },
    Profile {
        name: "wind",
        level_meaning: "gust sigma per axis, m/s (2 s correlation, drag on)",
        default_level: 1.5,
    },
    Profile {
        name: "thrust_saturation",
        level_meaning: "largest thrust over the weight",
        default_level: 1.15,
    },
    Profile {
        name: "late_obstacle",
        level_meaning: "obstacle detection range, m (from the scenario's own start: random starts rarely pass an obstacle)",
        default_level: 1.0,
    },
];

/// A profile by name.
pub fn profile(name: &str) -> Result<Profile, String> {
    PROFILES
        .iter()
        .copied()
        .find(|p| p.name == name)
        .ok_or_else(|| {
            format!(
                "unknown profile `{name}` (known: {})",
                PROFILES
                    .iter()
                    .map(|p| p.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}

/// Run `i`'s scenario: a random start inside the field-of-view domain (height 10-25 m, the
/// target within 35 deg of the vertical; `late_obstacle` keeps the scenario's start), the
/// profile's faults at `level`, the run's seed.
pub fn run_scenario(base: &Scenario, p: &Profile, level: f64, i: u64) -> Scenario {
    let mut sc = base.clone();
    sc.seed = base.seed.wrapping_mul(1_000_003).wrapping_add(i);
    let mut r = rng(sc.seed, Stream::Campaign);
    let h: f64 = r.random_range(10.0..25.0);
    let ratio: f64 = r.random_range(0.0..0.7);
    let az: f64 = r.random_range(0.0..std::f64::consts::TAU);
    let t = base.target.position_ned_m;
    if p.name != "late_obstacle" {
        sc.initial.position_ned_m = [t[0] + h * ratio * az.cos(), t[1] + h * ratio * az.sin(), -h];
        sc.initial.velocity_ned_m_s = [0.0; 3];
    }
    sc.imu.attitude_noise_rad = sc.imu.attitude_noise_rad.max(0.002);
    sc.imu.gyro_noise_rad_s = sc.imu.gyro_noise_rad_s.max(0.005);
    match p.name {
        "frame_drop" => sc.faults.frame_drop_rate = level,
        "latency" => {
            sc.latency.flow_s = level;
            sc.latency.target_s = level;
        }
        "gyro_bias" => {
            sc.imu.gyro_bias_sigma_rad_s = level;
            sc.imu.gyro_noise_rad_s = 0.01;
        }
        "flow_outliers" => {
            sc.faults.flow_outlier_rate = level;
            sc.faults.flow_outlier_scale_1_s = 0.5;
        }
        "target_dropout" => sc.faults.target_dropout_rate = level,
        "stuck_flow" => sc.faults.flow_stuck_after_s = level,
        "wind" => {
            sc.wind.gust_sigma_m_s = level;
            sc.wind.gust_time_constant_s = 2.0;
            sc.vehicle.drag_n_per_m2_s2 = 0.37;
        }
        "thrust_saturation" => {
            sc.vehicle.max_thrust_n = level * sc.vehicle.mass_kg * sc.sim.gravity_m_s2
        }
        "late_obstacle" => sc.faults.obstacle_detection_range_m = level,
        _ => {}
    }
    sc
}

/// A run that did not succeed.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    /// Run index.
    pub run: u64,
    /// Its seed.
    pub seed: u64,
    /// How it ended.
    pub exit_reason: String,
    /// The command that flies it again.
    pub replay: String,
}

/// A profile's figures.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileSummary {
    /// Profile.
    pub profile: String,
    /// Its level.
    pub level: f64,
    /// What the level means.
    pub level_meaning: String,
    /// Runs.
    pub runs: u64,
    /// Landed with an impact under 0.5 m/s and no collision.
    pub succeeded: u64,
    /// `succeeded / runs`.
    pub success_rate: f64,
    /// Worst impact speed of the landed runs, m/s.
    pub worst_impact_m_s: Option<f64>,
    /// Smallest obstacle clearance, m.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Entries into influence spheres, summed.
    pub influence_entries: u64,
    /// Collisions.
    pub collisions: u64,
    /// Diverged runs.
    pub diverged: u64,
    /// Timeouts.
    pub timeouts: u64,
    /// Target lost from view.
    pub target_lost: u64,
    /// The first failures.
    pub failures: Vec<Failure>,
}

/// Success: landed under 0.5 m/s without touching an obstacle.
pub fn succeeded(s: &Summary) -> bool {
    s.exit == ExitStatus::Landed && s.impact_speed_m_s.is_some_and(|v| v < 0.5)
}

/// Fly `runs` runs of one profile.
pub fn campaign(
    base: &Scenario,
    scenario_path: &str,
    p: &Profile,
    level: f64,
    runs: u64,
    progress: bool,
) -> ProfileSummary {
    campaign_with(
        base,
        &format!("ofsim campaign {scenario_path}"),
        p,
        level,
        runs,
        progress,
        |sc| run(sc, None),
    )
}

/// [`campaign`] with another way to fly a run (`ofvision` flies them with vision in the loop);
/// `replay_prefix` is the command that flies one again, before its `--profiles` argument.
pub fn campaign_with(
    base: &Scenario,
    replay_prefix: &str,
    p: &Profile,
    level: f64,
    runs: u64,
    progress: bool,
    fly: impl Fn(&Scenario) -> Summary + Sync,
) -> ProfileSummary {
    let bar = if progress {
        let b = ProgressBar::new(runs);
        if let Ok(style) = ProgressStyle::with_template(&format!(
            "{:>18} {{bar:40}} {{pos}}/{{len}} runs, eta {{eta}}",
            p.name
        )) {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    };
    let results: Vec<(u64, u64, Summary)> = (0..runs)
        .into_par_iter()
        .map(|i| {
            let sc = run_scenario(base, p, level, i);
            let s = fly(&sc);
            bar.inc(1);
            (i, sc.seed, s)
        })
        .collect();
    bar.finish_and_clear();
    let count = |e: ExitStatus| results.iter().filter(|(_, _, s)| s.exit == e).count() as u64;
    let ok = results.iter().filter(|(_, _, s)| succeeded(s)).count() as u64;
    let failures = results
        .iter()
        .filter(|(_, _, s)| !succeeded(s))
        .take(10)
        .map(|(i, seed, s)| Failure {
            run: *i,
            seed: *seed,
            exit_reason: s.exit_reason.clone(),
            replay: format!("{replay_prefix} --profiles {} --level {level} --replay {i} --out runs/replay-{}-{i}", p.name, p.name),
        })
        .collect();
    ProfileSummary {
        profile: p.name.into(),
        level,
        level_meaning: p.level_meaning.into(),
        runs,
        succeeded: ok,
        success_rate: ok as f64 / runs.max(1) as f64,
        worst_impact_m_s: results
            .iter()
            .filter_map(|(_, _, s)| s.impact_speed_m_s)
            .reduce(f64::max),
        min_obstacle_clearance_m: results
            .iter()
            .filter_map(|(_, _, s)| s.min_obstacle_clearance_m)
            .reduce(f64::min),
        influence_entries: results
            .iter()
            .map(|(_, _, s)| u64::from(s.influence_entries))
            .sum(),
        collisions: count(ExitStatus::Collision),
        diverged: count(ExitStatus::Diverged),
        timeouts: count(ExitStatus::Timeout),
        target_lost: count(ExitStatus::TargetLeftView),
        failures,
    }
}

/// The campaign options `ofsim campaign` and `ofvision campaign` share (each adds its scenario
/// and its own default number of runs).
#[derive(Debug, Clone, clap::Args)]
pub struct CampaignArgs {
    /// Profiles, comma-separated (`all` for every one).
    #[arg(long, value_delimiter = ',', default_value = "nominal")]
    pub profiles: Vec<String>,
    /// The fault level (default: each profile's own).
    #[arg(long)]
    pub level: Option<f64>,
    /// Levels to sweep, to find where a profile stops working.
    #[arg(long, value_delimiter = ',')]
    pub levels: Vec<f64>,
    /// Fly one run again, with its log and a figure, into --out.
    #[arg(long)]
    pub replay: Option<u64>,
    /// JSON summary (or, with --replay, the run's folder).
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The profiles named (`all`: every one), or the first unknown name's error.
pub fn profiles_named(names: &[String]) -> Result<Vec<Profile>, String> {
    if names.iter().any(|p| p == "all") {
        return Ok(PROFILES.to_vec());
    }
    names.iter().map(|p| profile(p)).collect()
}

/// Every profile at its levels (`levels`, else `level`, else the profile's own), each flown by
/// [`campaign_with`]; a line per profile and level on stderr, after `tool: `.
#[allow(clippy::too_many_arguments)]
pub fn campaigns_with(
    base: &Scenario,
    replay_prefix: &str,
    profiles: &[Profile],
    level: Option<f64>,
    levels: &[f64],
    runs: u64,
    progress: bool,
    tool: &str,
    fly: impl Fn(&Scenario) -> Summary + Sync,
) -> Vec<ProfileSummary> {
    let mut rows = Vec::new();
    for p in profiles {
        let lv: Vec<f64> = if levels.is_empty() {
            vec![level.unwrap_or(p.default_level)]
        } else {
            levels.to_vec()
        };
        for l in lv {
            let t0 = std::time::Instant::now();
            let r = campaign_with(base, replay_prefix, p, l, runs, progress, &fly);
            eprintln!(
                "{tool}: {} at {l}: {:.2} % of {runs} in {:.1} s",
                p.name,
                100.0 * r.success_rate,
                t0.elapsed().as_secs_f64()
            );
            rows.push(r);
        }
    }
    rows
}

/// The markdown table, a blank line, then each profile's first three failures with their replay
/// commands.
pub fn report(rows: &[ProfileSummary]) -> String {
    let mut s = markdown(rows);
    s.push('\n');
    for r in rows {
        for f in r.failures.iter().take(3) {
            s += &format!(
                "{} run {} ({}): {}\n    replay: {}\n",
                r.profile, f.run, f.seed, f.exit_reason, f.replay
            );
        }
    }
    s
}

/// The summaries as JSON at `path` (atomically).
pub fn write_json(path: &std::path::Path, rows: &[ProfileSummary]) -> Result<(), String> {
    let json = serde_json::to_vec_pretty(rows).map_err(|e| e.to_string())?;
    crate::output::write_atomic(path, &json).map_err(|e| format!("{}: {e}", path.display()))
}

/// Markdown table of profile summaries.
pub fn markdown(rows: &[ProfileSummary]) -> String {
    let mut s = String::from("| profile | level | runs | success | worst impact m/s | min clearance m | B_o entries | collisions | diverged | timeouts | target lost |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {:.2} % | {} | {} | {} | {} | {} | {} | {} |\n",
            r.profile,
            r.level,
            r.runs,
            100.0 * r.success_rate,
            r.worst_impact_m_s.map_or("-".into(), |v| format!("{v:.3}")),
            r.min_obstacle_clearance_m
                .map_or("-".into(), |v| format!("{v:.3}")),
            r.influence_entries,
            r.collisions,
            r.diverged,
            r.timeouts,
            r.target_lost
        );
    }
    s
}
