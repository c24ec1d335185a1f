//! Monte Carlo campaigns: `N` seeded runs of a scenario over random starts inside the
//! field-of-view domain and random fault draws, one fault profile at a time, with a summary per
//! profile and the failing runs listed so that each can be replayed by one command.
//!
//! Run `i` of a campaign has the seed `scenario.seed * 1_000_003 + i`; its start and its fault
//! draws come from that seed alone, so `--replay i` flies exactly that run again.

use crate::metrics::Summary;
use crate::provenance::Provenance;
use crate::rng::{rng, Stream};
use crate::scenario::{Scenario, ScenarioError};
use crate::sim::ExitStatus;
use crate::sweep::Shard;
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
    /// Flow and target latency, s, with [`LATENCY_JITTER_S`] of jitter.
    LatencyJitter,
    /// Largest turn of the scenario's headings (the start's yaw and the yaw setpoint, one
    /// uniform draw for both), rad: the target, the pad and the ground seen at any heading.
    Heading,
    /// Largest descent at the start, m/s: a start [`HIGH_START_M`] up, nearly over the target,
    /// descending at up to the level (the class of docs/vision-in-the-loop.md, "A target hidden
    /// by an obstacle", that the other profiles' starts, at rest 10-25 m up, never sample).
    HighDescent,
}

/// The `high_descent` profile's start heights, m: from where the pad is found well (its 4 m
/// marker about 26 px across at 35 m) to where its confidence nears the detector's threshold
/// (about 0.3 at 50 m, 0.2 at 60 m; docs/vision-in-the-loop.md).
pub const HIGH_START_M: (f64, f64) = (35.0, 50.0);

/// The `high_descent` profile's largest offset from the target per metre of height (about
/// 6 degrees from the vertical; the starts that showed the class were 2-4 degrees off).
pub const HIGH_START_RATIO: f64 = 0.1;

/// The `high_descent` profile's largest horizontal speed at the start, per axis, m/s.
pub const HIGH_START_SIDEWAYS_M_S: f64 = 0.3;

/// The jitter of the `latency_jitter` profile, s (one normal draw a frame): USB/CSI transfer
/// and decoding vary by a few ms; 10 ms is issue 15's figure.
pub const LATENCY_JITTER_S: f64 = 0.01;

impl Profile {
    /// Every profile.
    pub const ALL: [Self; 13] = [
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
        Self::LatencyJitter,
        Self::Heading,
        Self::HighDescent,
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
            Self::LatencyJitter => "latency_jitter",
            Self::Heading => "heading",
            Self::HighDescent => "high_descent",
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
            Self::LatencyJitter => "flow and target latency, s, plus 10 ms of jitter (a normal draw a frame)",
            Self::Heading => "largest turn of the start's yaw and the yaw setpoint (one uniform draw for both), rad",
            Self::HighDescent => "largest descent at the start, m/s (uniform from 0; the start 35-50 m up within 6 degrees of the vertical over the target, up to 0.3 m/s sideways per axis; with obstacles the scenario's start, jittered, and this velocity added to its own)",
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
            Self::LatencyJitter => 0.1,
            Self::Heading => std::f64::consts::PI,
            Self::HighDescent => 4.0,
        }
    }

    /// The levels a campaign flies the profile at: those `asked` for, else its own
    /// ([`Profile::default_level`]). The nominal profile has no level and is flown once, at 0,
    /// whatever is asked (`--level 0.5` flew nominal runs and reported them at 0.5); a level
    /// asked for that is not a finite number is refused for every profile.
    pub fn levels(&self, asked: &[f64]) -> Result<Vec<f64>, CampaignError> {
        if let Some(bad) = asked.iter().find(|l| !l.is_finite()) {
            return Err(CampaignError::Level(*bad));
        }
        Ok(if *self == Self::Nominal || asked.is_empty() {
            vec![self.default_level()]
        } else {
            asked.to_vec()
        })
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
            Self::LatencyJitter => {
                sc.latency.flow_s = level;
                sc.latency.target_s = level;
                sc.latency.jitter_s = LATENCY_JITTER_S;
            }
            // Drawn in `run_scenario`, from the run's stream.
            Self::Heading | Self::HighDescent => {}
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

/// How far a scenario with obstacles may have its start moved in a campaign, per axis, m.
pub const OBSTACLE_START_JITTER_M: f64 = 0.3;

/// Run `i`'s scenario: a random start inside the field-of-view domain (height 10-25 m, the
/// target within 35 deg of the vertical; a scenario with obstacles keeps its start, moved by up
/// to [`OBSTACLE_START_JITTER_M`] on each axis, so that its obstacles stay where the flight
/// meets them; `late_obstacle` keeps the scenario's start), the profile's faults at `level`,
/// the run's seed (a new ground texture, new sensor noise); the `heading` profile turns the
/// start's yaw and the yaw setpoint by one draw uniform in `[-level, level]` rad (wrapped to
/// `(-pi, pi]`), the draw after the start's, so that every other profile's runs are as they
/// were; the `high_descent` profile draws its own start after those
/// ([`Profile::HighDescent`]). A level the scenario's checks refuse (a rate of 1, a NaN) is that
/// error.
pub fn run_scenario(
    base: &Scenario,
    p: Profile,
    level: f64,
    i: u64,
) -> Result<Scenario, ScenarioError> {
    let mut sc = base.clone();
    sc.seed = run_seed(base, i);
    let mut r = rng(sc.seed, Stream::Campaign);
    let h: f64 = r.random_range(10.0..25.0);
    let ratio: f64 = r.random_range(0.0..0.7);
    let az: f64 = r.random_range(0.0..std::f64::consts::TAU);
    let t = base.target.position_ned_m;
    if p == Profile::LateObstacle {
        // The scenario's start.
    } else if base.obstacles.is_empty() {
        sc.initial.position_ned_m = [t[0] + h * ratio * az.cos(), t[1] + h * ratio * az.sin(), -h];
        sc.initial.velocity_ned_m_s = [0.0; 3];
    } else {
        let j = OBSTACLE_START_JITTER_M;
        for x in &mut sc.initial.position_ned_m {
            *x += r.random_range(-j..j);
        }
    }
    if p == Profile::Heading {
        let u: f64 = r.random();
        turn_headings(&mut sc, (2.0 * u - 1.0) * level);
    }
    if p == Profile::HighDescent {
        start_high_descending(&mut sc, &mut r, t, level);
    }
    sc.imu.attitude_noise_rad = sc.imu.attitude_noise_rad.max(0.002);
    sc.imu.gyro_noise_rad_s = sc.imu.gyro_noise_rad_s.max(0.005);
    p.apply(&mut sc, level);
    sc.validate().map_err(|e| ScenarioError {
        origin: crate::scenario::Origin::Flags(format!("--profiles {p} --level {level:?}")),
        key: e.key,
        line: None,
        kind: e.kind,
    })?;
    Ok(sc)
}

/// The `high_descent` start, drawn from `r` after the run's usual start: [`HIGH_START_M`] up,
/// within [`HIGH_START_RATIO`] of the height beside the target `t`, descending at `u` times
/// `max_descent_m_s` (`u` uniform in [0, 1]) with up to [`HIGH_START_SIDEWAYS_M_S`] sideways
/// on each axis. A scenario with obstacles keeps its (jittered) start, so that its obstacles
/// stay where the flight meets them, and adds the velocity to its own.
fn start_high_descending(sc: &mut Scenario, r: &mut impl Rng, t: [f64; 3], max_descent_m_s: f64) {
    let h: f64 = r.random_range(HIGH_START_M.0..HIGH_START_M.1);
    let ratio: f64 = r.random_range(0.0..HIGH_START_RATIO);
    let az: f64 = r.random_range(0.0..std::f64::consts::TAU);
    let s = HIGH_START_SIDEWAYS_M_S;
    let v = [
        r.random_range(-s..s),
        r.random_range(-s..s),
        max_descent_m_s * r.random::<f64>(),
    ];
    if sc.obstacles.is_empty() {
        sc.initial.position_ned_m = [t[0] + h * ratio * az.cos(), t[1] + h * ratio * az.sin(), -h];
        sc.initial.velocity_ned_m_s = v;
    } else {
        for (own, add) in sc.initial.velocity_ned_m_s.iter_mut().zip(v) {
            *own += add;
        }
    }
}

/// Turn the scenario's start yaw and its yaw setpoint by `turn_rad`, each wrapped to
/// `(-pi, pi]`.
fn turn_headings(sc: &mut Scenario, turn_rad: f64) {
    let wrap = |a: f64| {
        let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        if w <= -std::f64::consts::PI {
            w + std::f64::consts::TAU
        } else {
            w
        }
    };
    let yaw = &mut sc.initial.attitude_rpy_rad[2];
    *yaw = wrap(*yaw + turn_rad);
    let sp = &mut sc.controller.params.yaw_sp_rad;
    *sp = wrap(f64::from(*sp) + turn_rad) as f32;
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
    /// Landed: touched down under 0.5 m/s, no collision.
    pub succeeded: u64,
    /// `succeeded / runs`.
    pub success_rate: f64,
    /// Worst impact speed of the runs that touched down (landed or crashed), m/s.
    pub worst_impact_m_s: Option<f64>,
    /// The run of the worst impact (the lowest index of a tie): `--replay` it.
    pub worst_impact_run: Option<u64>,
    /// Smallest obstacle clearance, m.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Entries into influence spheres, summed.
    pub influence_entries: u64,
    /// Touchdowns at or above 0.5 m/s.
    pub crashed: u64,
    /// Collisions.
    pub collisions: u64,
    /// Diverged runs (and refused ones).
    pub diverged: u64,
    /// Timeouts.
    pub timeouts: u64,
    /// Target lost from view.
    pub target_lost: u64,
    /// The first failures (lowest run indices).
    pub failures: Vec<Failure>,
}

/// What a campaign flies: a scenario, how many runs of each profile and level, which of them
/// (a shard), and the command that replays one (before its `--profiles` argument, for the
/// failures' replay lines).
#[derive(Debug, Clone)]
pub struct Plan<'a> {
    /// The scenario the runs start from.
    pub base: &'a Scenario,
    /// The replay command's prefix, e.g. `ofsim campaign data/scenarios/noisy_tracking.toml`.
    pub replay_prefix: String,
    /// Runs of each profile and level, 1 to [`MAX_RUNS`].
    pub runs: u64,
    /// The runs this process flies: index `i` when `i % n == k`.
    pub shard: Shard,
}

/// The most runs of a campaign (1e8: a day on a hundred cores).
pub const MAX_RUNS: u64 = 100_000_000;

/// How many failures a profile's summary lists.
pub const LISTED_FAILURES: usize = 10;

/// Why a campaign is refused before it flies.
#[derive(Debug, Clone, PartialEq)]
pub enum CampaignError {
    /// The number of runs is 0 or above [`MAX_RUNS`].
    Runs(u64),
    /// A level that is not a finite number.
    Level(f64),
    /// The profile's faults at this level break the scenario's checks.
    Scenario(ScenarioError),
    /// Shards of different campaigns, or not every shard once.
    Shards(&'static str),
}

impl fmt::Display for CampaignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Runs(n) => write!(f, "runs must be 1 to {MAX_RUNS}, not {n}"),
            Self::Level(l) => write!(f, "a level must be a finite number, not {l}"),
            Self::Scenario(e) => e.fmt(f),
            Self::Shards(why) => write!(f, "campaign shards: {why}"),
        }
    }
}

impl std::error::Error for CampaignError {}

/// The mergeable figures of some runs of one profile and level: counts, extremes, and the
/// failures of lowest index. Tallies of disjoint runs merge into the tally of their union, in
/// any order, to the same figures (the extremes are order-free and the failures are sorted).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// Runs tallied.
    pub runs: u64,
    /// Landed.
    pub succeeded: u64,
    /// Worst impact, m/s.
    pub worst_impact_m_s: Option<f64>,
    /// The run of the worst impact, the lowest index of a tie (absent from parts written before
    /// it was kept).
    #[serde(default)]
    pub worst_impact_run: Option<u64>,
    /// Smallest obstacle clearance, m.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Influence-sphere entries.
    pub influence_entries: u64,
    /// Hard touchdowns.
    pub crashed: u64,
    /// Collisions.
    pub collisions: u64,
    /// Divergences.
    pub diverged: u64,
    /// Timeouts.
    pub timeouts: u64,
    /// Target lost.
    pub target_lost: u64,
    /// `(run, seed, exit reason)` of the failures of lowest index, at most [`LISTED_FAILURES`].
    pub failures: Vec<(u64, u64, String)>,
}

/// `pick` of both when both are present, else the one present.
fn max_opt<T>(a: Option<T>, b: Option<T>, pick: fn(T, T) -> T) -> Option<T> {
    match (a, b) {
        (Some(x), Some(y)) => Some(pick(x, y)),
        (x, None) => x,
        (None, y) => y,
    }
}

impl Tally {
    /// Run `i` (seed `seed`) ended as `s`.
    pub fn one(i: u64, seed: u64, s: &Summary) -> Self {
        let is = |e: ExitStatus| u64::from(s.exit == e);
        let ok = s.landed_safely();
        Self {
            runs: 1,
            succeeded: u64::from(ok),
            worst_impact_m_s: s.impact_speed_m_s,
            worst_impact_run: s.impact_speed_m_s.map(|_| i),
            min_obstacle_clearance_m: s.min_obstacle_clearance_m,
            influence_entries: u64::from(s.influence_entries),
            crashed: is(ExitStatus::Crashed),
            collisions: is(ExitStatus::Collision),
            diverged: is(ExitStatus::Diverged),
            timeouts: is(ExitStatus::Timeout),
            target_lost: is(ExitStatus::TargetLeftView),
            failures: if ok {
                Vec::new()
            } else {
                vec![(i, seed, s.exit_reason.clone())]
            },
        }
    }

    /// The tally of both (disjoint runs).
    pub fn merge(mut self, o: Self) -> Self {
        self.runs += o.runs;
        self.succeeded += o.succeeded;
        let worst = max_opt(self.worst_impact_m_s, o.worst_impact_m_s, f64::max);
        self.worst_impact_run = match (self.worst_impact_m_s == worst, o.worst_impact_m_s == worst)
        {
            (true, true) => max_opt(self.worst_impact_run, o.worst_impact_run, u64::min),
            (true, false) => self.worst_impact_run,
            (false, true) => o.worst_impact_run,
            (false, false) => None,
        };
        self.worst_impact_m_s = worst;
        self.min_obstacle_clearance_m = max_opt(
            self.min_obstacle_clearance_m,
            o.min_obstacle_clearance_m,
            f64::min,
        );
        self.influence_entries += o.influence_entries;
        self.crashed += o.crashed;
        self.collisions += o.collisions;
        self.diverged += o.diverged;
        self.timeouts += o.timeouts;
        self.target_lost += o.target_lost;
        self.failures.extend(o.failures);
        self.failures.sort_by_key(|f| f.0);
        self.failures.truncate(LISTED_FAILURES);
        self
    }
}

/// The seed of run `i` of a campaign of `base`.
pub fn run_seed(base: &Scenario, i: u64) -> u64 {
    base.seed.wrapping_mul(1_000_003).wrapping_add(i)
}

/// Check a plan's runs and a level before any run.
fn check(plan: &Plan<'_>, p: Profile, level: f64) -> Result<(), CampaignError> {
    if !(1..=MAX_RUNS).contains(&plan.runs) {
        return Err(CampaignError::Runs(plan.runs));
    }
    if !level.is_finite() {
        return Err(CampaignError::Level(level));
    }
    run_scenario(plan.base, p, level, 0).map_err(CampaignError::Scenario)?;
    Ok(())
}

/// Fly the runs of the plan's shard of profile `p` at `level` with `fly`, in parallel;
/// `progress` is called after each run. A plan or level the scenario refuses is that error,
/// before any run. Memory does not grow with the number of runs (the runs are tallied as they
/// end).
pub fn campaign_tally(
    plan: &Plan<'_>,
    p: Profile,
    level: f64,
    fly: &(dyn Fn(&Scenario) -> Summary + Sync),
    progress: &(dyn Fn() + Sync),
) -> Result<Tally, CampaignError> {
    check(plan, p, level)?;
    let (k, n) = (plan.shard.k as u64, plan.shard.n as u64);
    let count = (plan.runs + n - 1 - k) / n;
    Ok((0..count)
        .into_par_iter()
        .map(|j| {
            let i = k + j * n;
            let s = match run_scenario(plan.base, p, level, i) {
                Ok(sc) => fly(&sc),
                Err(e) => Summary::refused(plan.base, &e.to_string()),
            };
            progress();
            Tally::one(i, run_seed(plan.base, i), &s)
        })
        .reduce(Tally::default, Tally::merge))
}

/// [`campaign_tally`] of the whole campaign (every shard), as its summary.
pub fn campaign(
    plan: &Plan<'_>,
    p: Profile,
    level: f64,
    fly: &(dyn Fn(&Scenario) -> Summary + Sync),
    progress: &(dyn Fn() + Sync),
) -> Result<ProfileSummary, CampaignError> {
    let whole = Plan {
        shard: Shard::ALL,
        ..plan.clone()
    };
    let t = campaign_tally(&whole, p, level, fly, progress)?;
    Ok(summary(&plan.replay_prefix, p, level, t))
}

/// A profile's summary from the tally of all its runs.
pub fn summary(replay_prefix: &str, p: Profile, level: f64, t: Tally) -> ProfileSummary {
    let name = p.name();
    let failures = t
        .failures
        .into_iter()
        .map(|(i, seed, exit_reason)| Failure {
            run: i,
            seed,
            exit_reason,
            replay: format!(
                "{replay_prefix} --profiles {name} --level {level} --replay {i} --out runs/replay-{name}-{i}"
            ),
        })
        .collect();
    ProfileSummary {
        profile: name.into(),
        level,
        level_meaning: p.level_meaning().into(),
        runs: t.runs,
        succeeded: t.succeeded,
        success_rate: t.succeeded as f64 / t.runs.max(1) as f64,
        worst_impact_m_s: t.worst_impact_m_s,
        worst_impact_run: t.worst_impact_run,
        min_obstacle_clearance_m: t.min_obstacle_clearance_m,
        influence_entries: t.influence_entries,
        crashed: t.crashed,
        collisions: t.collisions,
        diverged: t.diverged,
        timeouts: t.timeouts,
        target_lost: t.target_lost,
        failures,
    }
}

/// One shard's part of a campaign: each profile and level's tally, and what identifies the
/// campaign, so that [`merge_parts`] joins only parts of one campaign, each shard once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardPart {
    /// The replay prefix (names the scenario).
    pub replay_prefix: String,
    /// The base scenario's seed.
    pub seed: u64,
    /// Runs of the whole campaign per profile and level.
    pub runs: u64,
    /// This part's shard, `K/N`.
    pub shard: (usize, usize),
    /// `(profile, level, tally)` in the campaign's order.
    pub tallies: Vec<(Profile, f64, Tally)>,
    /// What made the part (set when it is written); parts of one campaign have the same.
    #[serde(default)]
    pub provenance: Option<Provenance>,
}

/// Join the parts of every shard of one campaign into its summaries: bit-identical to the
/// unsharded campaign's.
pub fn merge_parts(parts: &[ShardPart]) -> Result<Vec<ProfileSummary>, CampaignError> {
    let Some(first) = parts.first() else {
        return Err(CampaignError::Shards("no part given"));
    };
    let n = first.shard.1;
    let same = |p: &ShardPart| {
        p.replay_prefix == first.replay_prefix
            && p.seed == first.seed
            && p.runs == first.runs
            && p.shard.1 == n
            && p.provenance == first.provenance
            && p.tallies.len() == first.tallies.len()
            && p.tallies
                .iter()
                .zip(&first.tallies)
                .all(|(a, b)| a.0 == b.0 && a.1.to_bits() == b.1.to_bits())
    };
    if !parts.iter().all(same) {
        return Err(CampaignError::Shards(
            "the parts are of different campaigns",
        ));
    }
    let mut shards: Vec<usize> = parts.iter().map(|p| p.shard.0).collect();
    shards.sort_unstable();
    if shards != (0..n).collect::<Vec<_>>() {
        return Err(CampaignError::Shards("every shard 0..N must be given once"));
    }
    Ok(first
        .tallies
        .iter()
        .enumerate()
        .map(|(t, (p, level, _))| {
            let tally = parts
                .iter()
                .filter_map(|part| part.tallies.get(t))
                .map(|(_, _, tally)| tally.clone())
                .fold(Tally::default(), Tally::merge);
            summary(&first.replay_prefix, *p, *level, tally)
        })
        .collect())
}

/// The markdown table, a blank line, then per profile the run of its worst impact and its first
/// three failures with their replay commands.
pub fn report(rows: &[ProfileSummary]) -> String {
    let mut s = markdown(rows);
    s.push('\n');
    for r in rows {
        if let (Some(v), Some(i)) = (r.worst_impact_m_s, r.worst_impact_run) {
            s += &format!(
                "{} worst impact {v:.3} m/s: run {i} (`--replay {i}`)\n",
                r.profile
            );
        }
        for f in r.failures.iter().take(3) {
            s += &format!(
                "{} run {} ({}): {}\n    replay: {}\n",
                r.profile, f.run, f.seed, f.exit_reason, f.replay
            );
        }
    }
    s
}

/// A campaign's JSON: what made it, then its summaries.
#[derive(Debug, Serialize)]
struct CampaignJson<'a> {
    provenance: &'a Provenance,
    profiles: &'a [ProfileSummary],
}

/// The summaries as JSON: `{"provenance": ..., "profiles": [...]}`.
pub fn to_json(
    rows: &[ProfileSummary],
    provenance: &Provenance,
) -> Result<Vec<u8>, serde_json::Error> {
    serde_json::to_vec_pretty(&CampaignJson {
        provenance,
        profiles: rows,
    })
}

/// Markdown table of profile summaries.
pub fn markdown(rows: &[ProfileSummary]) -> String {
    let mut s = String::from("| profile | level | runs | success | worst impact m/s | min clearance m | B_o entries | crashed | collisions | diverged | timeouts | target lost |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {:.2} % | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.profile,
            r.level,
            r.runs,
            100.0 * r.success_rate,
            r.worst_impact_m_s.map_or("-".into(), |v| format!("{v:.3}")),
            r.min_obstacle_clearance_m
                .map_or("-".into(), |v| format!("{v:.3}")),
            r.influence_entries,
            r.crashed,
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

    /// A profile flies the levels asked for, else its own; the nominal profile, which has no
    /// level, flies once at 0 whatever is asked (it was labelled with the level asked).
    #[test]
    fn the_nominal_profile_has_no_level_to_ask_for() {
        assert_eq!(Profile::Wind.levels(&[]), Ok(vec![1.5]));
        assert_eq!(Profile::Wind.levels(&[0.5, 3.0]), Ok(vec![0.5, 3.0]));
        assert_eq!(Profile::Nominal.levels(&[]), Ok(vec![0.0]));
        assert_eq!(Profile::Nominal.levels(&[1e308, -0.5]), Ok(vec![0.0]));
        for p in [Profile::Nominal, Profile::Wind] {
            assert!(
                matches!(p.levels(&[0.1, f64::NAN]), Err(CampaignError::Level(l)) if l.is_nan())
            );
        }
    }

    /// A shard's part carries its figures as JSON numbers; the merge must read back the very
    /// bits written, or a merged campaign differs from the unsharded one in a last digit
    /// (serde_json's default float parser is not correctly rounded: ofsim turns on its
    /// `float_roundtrip`).
    #[test]
    fn json_numbers_read_back_the_bits_written() {
        use rand::Rng;
        let mut r = crate::rng::rng(3, crate::rng::Stream::Campaign);
        for _ in 0..100_000 {
            let x: f64 = r.random::<f64>() * 10f64.powi(r.random_range(-8..8));
            let back: f64 = serde_json::from_str(&serde_json::to_string(&x).unwrap()).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:e}");
        }
        // The value that showed it (10 000 noisy runs in four shards).
        let x = 0.205_193_357_961_180_18_f64;
        let back: f64 = serde_json::from_str(&serde_json::to_string(&x).unwrap()).unwrap();
        assert_eq!(back.to_bits(), x.to_bits());
    }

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
