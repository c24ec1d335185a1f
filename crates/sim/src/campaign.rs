//! Monte Carlo campaigns: `N` seeded runs of a scenario over random starts inside the
//! field-of-view domain and random fault draws, one fault profile at a time, with a summary per
//! profile and the failing runs listed so that each can be replayed by one command.
//!
//! Run `i` of a campaign has the seed `scenario.seed * 1_000_003 + i`; its start and its fault
//! draws come from that seed alone, so `--replay i` flies exactly that run again.

use crate::metrics::Summary;
use crate::rng::{rng, Stream};
use crate::scenario::{Scenario, ScenarioError};
use crate::sim::ExitStatus;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A fault profile: what a campaign changes in each run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(
    feature = "clap",
    derive(clap::ValueEnum),
    value(rename_all = "snake_case")
)]
pub enum Profile {
    /// None (IMU noise 0.002 rad, 0.005 rad/s; the scenario's flow noise).
    Nominal,
    /// Probability that a camera frame is lost.
    FrameDrop,
    /// Flow and target latency, s.
    Latency,
    /// Gyro bias sigma per axis, rad/s (plus 0.01 rad/s of noise).
    GyroBias,
    /// Probability of a Cauchy outlier of scale 0.5 1/s on a flow sample.
    FlowOutliers,
    /// Probability that the target is missed in a frame.
    TargetDropout,
    /// Time the flow sensor freezes, s.
    StuckFlow,
    /// Gust sigma per axis, m/s (2 s correlation, drag on).
    Wind,
    /// Largest thrust over the weight.
    ThrustSaturation,
    /// Obstacle detection range, m.
    LateObstacle,
}

impl Profile {
    /// Every profile.
    pub const ALL: [Self; 10] = [
        Self::Nominal,
        Self::FrameDrop,
        Self::Latency,
        Self::GyroBias,
        Self::FlowOutliers,
        Self::TargetDropout,
        Self::StuckFlow,
        Self::Wind,
        Self::ThrustSaturation,
        Self::LateObstacle,
    ];

    /// Its name on the command line and in the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Nominal => "nominal",
            Self::FrameDrop => "frame_drop",
            Self::Latency => "latency",
            Self::GyroBias => "gyro_bias",
            Self::FlowOutliers => "flow_outliers",
            Self::TargetDropout => "target_dropout",
            Self::StuckFlow => "stuck_flow",
            Self::Wind => "wind",
            Self::ThrustSaturation => "thrust_saturation",
            Self::LateObstacle => "late_obstacle",
        }
    }

    /// What its level means.
    pub fn level_meaning(&self) -> &'static str {
        match self {
            Self::Nominal => "none (IMU noise 0.002 rad, 0.005 rad/s; the scenario's flow noise)",
            Self::FrameDrop => "probability that a camera frame is lost",
            Self::Latency => "flow and target latency, s",
            Self::GyroBias => "gyro bias sigma per axis, rad/s (plus 0.01 rad/s of noise)",
            Self::FlowOutliers => "probability of a Cauchy outlier of scale 0.5 1/s on a flow sample",
            Self::TargetDropout => "probability that the target is missed in a frame",
            Self::StuckFlow => "time the flow sensor freezes, s",
            Self::Wind => "gust sigma per axis, m/s (2 s correlation, drag on)",
            Self::ThrustSaturation => "largest thrust over the weight",
            Self::LateObstacle => "obstacle detection range, m (from the scenario's own start: random starts rarely pass an obstacle)",
        }
    }

    /// The level campaigns use by default.
    pub fn default_level(&self) -> f64 {
        match self {
            Self::Nominal => 0.0,
            Self::FrameDrop => 0.3,
            Self::Latency => 0.08,
            Self::GyroBias => 0.02,
            Self::FlowOutliers => 0.05,
            Self::TargetDropout => 0.5,
            Self::StuckFlow => 10.0,
            Self::Wind => 1.5,
            Self::ThrustSaturation => 1.15,
            Self::LateObstacle => 1.0,
        }
    }

    /// Set the profile's faults at `level` in `sc`.
    fn apply(&self, sc: &mut Scenario, level: f64) {
        match self {
            Self::Nominal => {}
            Self::FrameDrop => sc.faults.frame_drop_rate = level,
            Self::Latency => {
                sc.latency.flow_s = level;
                sc.latency.target_s = level;
            }
            Self::GyroBias => {
                sc.imu.gyro_bias_sigma_rad_s = level;
                sc.imu.gyro_noise_rad_s = 0.01;
            }
            Self::FlowOutliers => {
                sc.faults.flow_outlier_rate = level;
                sc.faults.flow_outlier_scale_1_s = 0.5;
            }
            Self::TargetDropout => sc.faults.target_dropout_rate = level,
            Self::StuckFlow => sc.faults.flow_stuck_after_s = level,
            Self::Wind => {
                sc.wind.gust_sigma_m_s = level;
                sc.wind.gust_time_constant_s = 2.0;
                sc.vehicle.drag_n_per_m2_s2 = 0.37;
            }
            Self::ThrustSaturation => {
                sc.vehicle.max_thrust_n = level * sc.vehicle.mass_kg * sc.sim.gravity_m_s2
            }
            Self::LateObstacle => sc.faults.obstacle_detection_range_m = level,
        }
    }
}

impl fmt::Display for Profile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no profile.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownProfile(pub String);

impl fmt::Display for UnknownProfile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let known: Vec<&str> = Profile::ALL.iter().map(Profile::name).collect();
        write!(
            f,
            "unknown profile `{}` (known: {})",
            self.0,
            known.join(", ")
        )
    }
}

impl std::error::Error for UnknownProfile {}

impl std::str::FromStr for Profile {
    type Err = UnknownProfile;
    fn from_str(s: &str) -> Result<Self, UnknownProfile> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| UnknownProfile(s.to_owned()))
    }
}

/// Run `i`'s scenario: a random start inside the field-of-view domain (height 10-25 m, the
/// target within 35 deg of the vertical; `late_obstacle` keeps the scenario's start), the
/// profile's faults at `level`, the run's seed. A level the scenario's checks refuse (a rate of
/// 1, a NaN) is that error.
pub fn run_scenario(
    base: &Scenario,
    p: Profile,
    level: f64,
    i: u64,
) -> Result<Scenario, ScenarioError> {
    let mut sc = base.clone();
    sc.seed = base.seed.wrapping_mul(1_000_003).wrapping_add(i);
    let mut r = rng(sc.seed, Stream::Campaign);
    let h: f64 = r.random_range(10.0..25.0);
    let ratio: f64 = r.random_range(0.0..0.7);
    let az: f64 = r.random_range(0.0..std::f64::consts::TAU);
    let t = base.target.position_ned_m;
    if p != Profile::LateObstacle {
        sc.initial.position_ned_m = [t[0] + h * ratio * az.cos(), t[1] + h * ratio * az.sin(), -h];
        sc.initial.velocity_ned_m_s = [0.0; 3];
    }
    sc.imu.attitude_noise_rad = sc.imu.attitude_noise_rad.max(0.002);
    sc.imu.gyro_noise_rad_s = sc.imu.gyro_noise_rad_s.max(0.005);
    p.apply(&mut sc, level);
    sc.validate().map_err(|e| ScenarioError {
        origin: crate::scenario::Origin::Override(format!("--profiles {p} --level {level}")),
        key: e.key,
        line: None,
        kind: e.kind,
    })?;
    Ok(sc)
}

/// A run that did not succeed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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

/// What a campaign flies: a scenario, how many runs of each profile and level, and the command
/// that replays one (before its `--profiles` argument, for the failures' replay lines).
#[derive(Debug, Clone)]
pub struct Plan<'a> {
    /// The scenario the runs start from.
    pub base: &'a Scenario,
    /// The replay command's prefix, e.g. `ofsim campaign data/scenarios/noisy_tracking.toml`.
    pub replay_prefix: String,
    /// Runs of each profile and level.
    pub runs: u64,
}

/// How many failures a profile's summary lists.
pub const LISTED_FAILURES: usize = 10;

/// Fly the plan's runs of profile `p` at `level` with `fly`, in parallel; `progress` is called
/// after each run. A level the scenario refuses is that error, before any run.
pub fn campaign(
    plan: &Plan<'_>,
    p: Profile,
    level: f64,
    fly: &(dyn Fn(&Scenario) -> Summary + Sync),
    progress: &(dyn Fn() + Sync),
) -> Result<ProfileSummary, ScenarioError> {
    run_scenario(plan.base, p, level, 0)?;
    let results: Vec<(u64, u64, Summary)> = (0..plan.runs)
        .into_par_iter()
        .map(|i| {
            let s = match run_scenario(plan.base, p, level, i) {
                Ok(sc) => fly(&sc),
                Err(e) => Summary::refused(plan.base, &e.to_string()),
            };
            progress();
            (i, plan.base.seed.wrapping_mul(1_000_003).wrapping_add(i), s)
        })
        .collect();
    Ok(summarise(plan, p, level, &results))
}

fn summarise(
    plan: &Plan<'_>,
    p: Profile,
    level: f64,
    results: &[(u64, u64, Summary)],
) -> ProfileSummary {
    let count = |e: ExitStatus| results.iter().filter(|(_, _, s)| s.exit == e).count() as u64;
    let ok = results.iter().filter(|(_, _, s)| s.landed_safely()).count() as u64;
    let name = p.name();
    let failures = results
        .iter()
        .filter(|(_, _, s)| !s.landed_safely())
        .take(LISTED_FAILURES)
        .map(|(i, seed, s)| Failure {
            run: *i,
            seed: *seed,
            exit_reason: s.exit_reason.clone(),
            replay: format!(
                "{} --profiles {name} --level {level} --replay {i} --out runs/replay-{name}-{i}",
                plan.replay_prefix
            ),
        })
        .collect();
    ProfileSummary {
        profile: name.into(),
        level,
        level_meaning: p.level_meaning().into(),
        runs: plan.runs,
        succeeded: ok,
        success_rate: ok as f64 / plan.runs.max(1) as f64,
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

/// The summaries as JSON.
pub fn to_json(rows: &[ProfileSummary]) -> Result<Vec<u8>, serde_json::Error> {
    serde_json::to_vec_pretty(rows)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_parse_by_name_and_a_misspelt_one_is_refused() {
        for p in Profile::ALL {
            assert_eq!(p.name().parse::<Profile>(), Ok(p));
        }
        assert_eq!(
            "frame_dorp".parse::<Profile>(),
            Err(UnknownProfile("frame_dorp".into()))
        );
    }
}
