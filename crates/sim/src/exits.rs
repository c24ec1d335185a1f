//! How a run ends: one constructor per outcome, each with its reason in words.

use crate::vehicle::V3;
use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExitStatus {
    /// The skids touched the ground under the safe impact speed (0.5 m/s).
    Landed,
    /// The skids touched the ground at or above the safe impact speed: a crash, not a landing.
    Crashed,
    /// The target left the camera's field of view.
    TargetLeftView,
    /// The vehicle hit an obstacle.
    Collision,
    /// The time limit passed.
    Timeout,
    /// The state became non-finite, flew away or turned over.
    Diverged,
}

/// The end of a run: its status, its reason and the flight time.
#[derive(Debug, Clone, PartialEq)]
pub struct Exit {
    /// Status.
    pub status: ExitStatus,
    /// Why, in words.
    pub reason: String,
    /// Flight time, s.
    pub flight_time_s: f64,
    /// At touchdown: the impact speed (m/s) and the horizontal distance from the target (m).
    pub touchdown: Option<(f64, f64)>,
}

impl Exit {
    /// No touchdown within the time limit.
    pub fn timeout(t_max_s: f64) -> Self {
        Self::new(
            ExitStatus::Timeout,
            format!("no touchdown within {t_max_s} s"),
            t_max_s,
        )
    }

    /// The target left the field of view at `t_s`.
    pub fn target_left_view(t_s: f64) -> Self {
        Self::new(
            ExitStatus::TargetLeftView,
            format!("target left the field of view at t = {t_s:.2} s"),
            t_s,
        )
    }

    /// The vehicle hit the obstacle at `position_ned_m` at `t_s`.
    pub fn collision(position_ned_m: &[f64; 3], t_s: f64) -> Self {
        Self::new(
            ExitStatus::Collision,
            format!("hit the obstacle at {position_ned_m:?} at t = {t_s:.2} s"),
            t_s,
        )
    }

    /// The state diverged at `t_s`: not finite, `|xi|` (m) too far, or turned over.
    pub fn diverged(t_s: f64, finite: bool, distance_m: f64, tilt_rad: f64) -> Self {
        Self::new(
            ExitStatus::Diverged,
            format!(
                "diverged at t = {t_s:.2} s (finite {finite}, |xi| {distance_m:.0} m, tilt {tilt_rad:.2} rad)"
            ),
            t_s,
        )
    }

    /// Touchdown at `t_s` with velocity `v_ned_m_s`, `error_m` from the target horizontally: a
    /// landing under `safe_impact_m_s`, else a crash.
    pub fn touchdown(t_s: f64, v_ned_m_s: &V3, error_m: f64, safe_impact_m_s: f64) -> Self {
        let impact = v_ned_m_s.norm();
        let (status, reason) = if impact < safe_impact_m_s {
            (
                ExitStatus::Landed,
                format!(
                    "landed at t = {t_s:.2} s, impact {impact:.3} m/s, {error_m:.2} m from the target"
                ),
            )
        } else {
            (
                ExitStatus::Crashed,
                format!(
                    "crashed at t = {t_s:.2} s: impact {impact:.3} m/s (a landing is under {safe_impact_m_s} m/s), {error_m:.2} m from the target"
                ),
            )
        };
        Self {
            touchdown: Some((impact, error_m)),
            ..Self::new(status, reason, t_s)
        }
    }

    /// A run that was not flown (its status is [`ExitStatus::Diverged`], so that no campaign
    /// counts it as a success).
    pub fn refused(why: &str) -> Self {
        Self::new(ExitStatus::Diverged, format!("{REFUSED}{why}"), 0.0)
    }

    fn new(status: ExitStatus, reason: String, flight_time_s: f64) -> Self {
        Self {
            status,
            reason,
            flight_time_s,
            touchdown: None,
        }
    }
}

/// The start of a refused run's exit reason ([`Exit::refused`]).
pub(crate) const REFUSED: &str = "refused: ";
