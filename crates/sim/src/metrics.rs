//! What a run measures of itself: the [`Summary`] its JSON holds, accumulated step by step.

use crate::exits::{Exit, ExitStatus};
use crate::frames::VisionSummary;
use crate::scenario::Scenario;
use crate::sensors::{FlowSensorMode, Source};
use crate::vehicle::{VehicleState, V3};
use serde::{Deserialize, Serialize};

/// The largest impact speed of a safe landing, m/s (the paper's "landing with a vertical speed
/// under 0.5 m/s", Sec. IV).
pub const SAFE_IMPACT_M_S: f64 = 0.5;

/// What a run writes in its JSON summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Exit status.
    pub exit: ExitStatus,
    /// Why, in words.
    pub exit_reason: String,
    /// Flight time, s.
    pub flight_time_s: f64,
    /// Speed at touchdown, m/s (landed only).
    pub impact_speed_m_s: Option<f64>,
    /// Horizontal distance from the target at touchdown, m (landed only).
    pub landing_error_m: Option<f64>,
    /// Smallest distance from the centre of mass to an obstacle point, m.
    pub min_obstacle_distance_m: Option<f64>,
    /// Smallest clearance to an obstacle's surface (distance minus its radius), m.
    pub min_obstacle_clearance_m: Option<f64>,
    /// Time spent inside influence spheres, s.
    pub time_inside_influence_s: f64,
    /// Entries into influence spheres.
    pub influence_entries: u32,
    /// Exits from influence spheres.
    pub influence_exits: u32,
    /// Largest tilt, rad.
    pub max_tilt_rad: f64,
    /// Largest speed, m/s.
    pub max_speed_m_s: f64,
    /// Controller steps spent in a fallback law.
    pub fallback_steps: u64,
    /// Measurements the controller refused as invalid.
    pub rejected_measurements: u64,
    /// Controller steps whose command was not finite (the vehicle then flies none; a fault of
    /// the controller, never seen).
    pub non_finite_commands: u64,
    /// What measured each input.
    #[serde(default)]
    pub sensing: SensingSummary,
    /// Vision in the loop's counts (runs that measure something from frames).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vision: Option<VisionSummary>,
}

/// What measured each input of a run.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SensingSummary {
    /// The flow: `ideal`, `noisy` or `vision`.
    pub flow: String,
    /// The target: `truth` or `vision`.
    pub target: Source,
    /// The obstacles: `truth` or `vision`.
    pub obstacles: Source,
}

impl SensingSummary {
    /// A scenario's.
    pub fn of(sc: &Scenario) -> Self {
        Self {
            flow: match sc.flow {
                FlowSensorMode::Ideal => "ideal",
                FlowSensorMode::Noisy { .. } => "noisy",
                FlowSensorMode::Vision { .. } => "vision",
            }
            .into(),
            target: sc.sensing.target,
            obstacles: sc.sensing.obstacles,
        }
    }
}

impl Summary {
    /// A run that was not flown: `exit_reason` is `refused: ` and why (its exit status is
    /// [`ExitStatus::Diverged`], so that no campaign counts it as a success).
    pub fn refused(sc: &Scenario, why: &str) -> Self {
        Self::new(sc).finish(Exit::refused(why))
    }

    /// Why the run was not flown, if it was refused ([`Summary::refused`]).
    pub fn refusal(&self) -> Option<&str> {
        self.exit_reason.strip_prefix(crate::exits::REFUSED)
    }

    /// A summary with nothing measured yet (and the timeout exit, until another one).
    pub fn new(sc: &Scenario) -> Self {
        Self {
            scenario: sc.name.clone(),
            seed: sc.seed,
            exit: ExitStatus::Timeout,
            exit_reason: String::new(),
            flight_time_s: sc.sim.t_max_s,
            impact_speed_m_s: None,
            landing_error_m: None,
            min_obstacle_distance_m: None,
            min_obstacle_clearance_m: None,
            time_inside_influence_s: 0.0,
            influence_entries: 0,
            influence_exits: 0,
            max_tilt_rad: 0.0,
            max_speed_m_s: 0.0,
            fallback_steps: 0,
            rejected_measurements: 0,
            non_finite_commands: 0,
            sensing: SensingSummary::of(sc),
            vision: None,
        }
        .finish(Exit::timeout(sc.sim.t_max_s))
    }

    /// The run ended with `exit`.
    pub fn finish(mut self, exit: Exit) -> Self {
        self.exit = exit.status;
        self.exit_reason = exit.reason;
        self.flight_time_s = exit.flight_time_s;
        if let Some((impact, error)) = exit.touchdown {
            self.impact_speed_m_s = Some(impact);
            self.landing_error_m = Some(error);
        }
        self
    }

    /// Landed (a touchdown under [`SAFE_IMPACT_M_S`], without a collision, which ends a run
    /// first): what every success count of the project means.
    pub fn landed_safely(&self) -> bool {
        self.exit == ExitStatus::Landed
    }
}

/// The step-by-step measures: tilt, speed, and the influence spheres' distances, time inside,
/// entries and exits.
#[derive(Debug, Clone)]
pub(crate) struct Metrics {
    /// The influence spheres: centre (NED, m) and radius (m).
    spheres: Vec<(V3, f64)>,
    inside: Vec<bool>,
}

impl Metrics {
    pub fn new(spheres: Vec<(V3, f64)>) -> Self {
        let inside = vec![false; spheres.len()];
        Self { spheres, inside }
    }

    /// After a physics step of `dt_s`: update `s`; return the tilt, rad.
    pub fn observe(&mut self, s: &mut Summary, state: &VehicleState, dt_s: f64) -> f64 {
        let tilt = (state.q_body_to_ned * V3::z()).z.clamp(-1.0, 1.0).acos();
        s.max_tilt_rad = s.max_tilt_rad.max(tilt);
        s.max_speed_m_s = s.max_speed_m_s.max(state.vel_ned_m_s.norm());
        for ((centre, radius), inside) in self.spheres.iter().zip(self.inside.iter_mut()) {
            let d = (state.pos_ned_m - centre).norm();
            s.min_obstacle_distance_m =
                Some(s.min_obstacle_distance_m.map_or(d, |m: f64| m.min(d)));
            let now = d <= *radius;
            if now {
                s.time_inside_influence_s += dt_s;
            }
            if now && !*inside {
                s.influence_entries += 1;
            }
            if !now && *inside {
                s.influence_exits += 1;
            }
            *inside = now;
        }
        tilt
    }
}
