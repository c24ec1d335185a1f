//! The autopilot's modes, as PX4 runs them for an offboard companion computer, on the
//! simulator's true state (the autopilot's own estimator: its GPS, barometer and attitude
//! filter).
//!
//! * **Hold** (PX4's Position mode with the sticks centred): level the vehicle's velocity to
//!   zero, `phi = -k v_y / g`, `theta = k v_x / g` (tilt within 0.3 rad), thrust
//!   `m (g + k v_z)` with `k = 1 1/s`. The vehicle starts in it, armed, hovering where the
//!   scenario puts it (taken off by the pilot).
//! * **Offboard** (main mode 6): the last SET_ATTITUDE_TARGET flown as it is: its quaternion,
//!   its normalised thrust mapped back through the hover point (`T = T_hover t / t_hover`).
//!   Without a setpoint for `offboard_loss_s` (PX4's `COM_OF_LOSS_T`) it falls back to Hold;
//!   entered before any setpoint it holds until the first (as ArduPilot's GUIDED does). With
//!   [`AutopilotParams::offboard_needs_stream`] (`ofsitl --px4-offboard-check`) it refuses the
//!   switch, as PX4 does, unless setpoints are arriving (ofrt's `safety.prime_offboard`).
//! * **Land**: Hold's horizontal law, descending at `land_speed_m_s`.

use ofsim::sitl::{PilotCommand, PilotInput};
use ofsim::vehicle::V3;

/// PX4's main modes (`custom_mode >> 16`).
pub const PX4_POSCTL: u32 = 3;
/// OFFBOARD.
pub const PX4_OFFBOARD: u32 = 6;
/// AUTO (sub mode LAND = 6 in `custom_mode >> 24`).
pub const PX4_AUTO: u32 = 4;
/// AUTO's LAND sub mode.
pub const PX4_AUTO_LAND: u32 = 6;

/// The mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlightMode {
    /// Holding the velocity at zero.
    Hold,
    /// Flying the companion's setpoints.
    Offboard,
    /// Landing.
    Land,
}

impl FlightMode {
    /// PX4's `custom_mode` word.
    pub fn custom_mode(self) -> u32 {
        match self {
            Self::Hold => PX4_POSCTL << 16,
            Self::Offboard => PX4_OFFBOARD << 16,
            Self::Land => (PX4_AUTO << 16) | (PX4_AUTO_LAND << 24),
        }
    }

    /// The mode of a `custom_mode` word, if it is one of ours.
    pub fn of_custom_mode(word: u32) -> Option<Self> {
        match ((word >> 16) & 0xff, word >> 24) {
            (PX4_POSCTL, _) => Some(Self::Hold),
            (PX4_OFFBOARD, _) => Some(Self::Offboard),
            (PX4_AUTO, PX4_AUTO_LAND) => Some(Self::Land),
            _ => None,
        }
    }
}

/// The autopilot's numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutopilotParams {
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// Gravity, m/s^2.
    pub gravity_m_s2: f64,
    /// The normalised thrust of hover (PX4's `MPC_THR_HOVER`). Ours: 0.5.
    pub hover_normalized: f64,
    /// Offboard setpoints older than this fall back to Hold, s. PX4: 1 (`COM_OF_LOSS_T`);
    /// ours 0.5.
    pub offboard_loss_s: f64,
    /// Land's descent speed, m/s. PX4: 0.7 (`MPC_LAND_SPEED`); ours 0.5.
    pub land_speed_m_s: f64,
    /// Refuse the switch to Offboard unless setpoints are arriving (the last one younger than
    /// `offboard_loss_s`), as PX4 does (its commander needs `offboard_control_mode` live).
    /// PX4: true; ours false (ArduPilot's GUIDED takes the switch first).
    pub offboard_needs_stream: bool,
}

/// A setpoint received: when (sim time, s), its quaternion `[w, x, y, z]` and thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// When.
    pub t_s: f64,
    /// Attitude.
    pub q_wxyz: [f32; 4],
    /// Normalised thrust.
    pub thrust: f32,
}

/// The autopilot's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Autopilot {
    /// The numbers.
    pub params: AutopilotParams,
    /// Armed.
    pub armed: bool,
    /// The mode.
    pub mode: FlightMode,
    /// The last setpoint.
    pub setpoint: Option<Received>,
    /// Setpoints received outside Offboard (ignored, counted: the companion must send none).
    pub setpoints_outside_offboard: u64,
    /// When Offboard was entered, s (its setpoint timeout counts from there at the earliest).
    pub offboard_since_s: f64,
}

const K_1_S: f64 = 1.0;
const MAX_TILT_RAD: f64 = 0.3;

impl Autopilot {
    /// Armed, holding.
    pub fn new(params: AutopilotParams) -> Self {
        Self {
            params,
            armed: true,
            mode: FlightMode::Hold,
            setpoint: None,
            setpoints_outside_offboard: 0,
            offboard_since_s: 0.0,
        }
    }

    /// Whether a request to switch to `mode` at `t_s` is taken ([`AutopilotParams::offboard_needs_stream`]).
    pub fn may_enter(&self, mode: FlightMode, t_s: f64) -> bool {
        mode != FlightMode::Offboard
            || self.mode == mode
            || !self.params.offboard_needs_stream
            || self
                .setpoint
                .is_some_and(|s| t_s - s.t_s <= self.params.offboard_loss_s)
    }

    /// Switch to `mode` at `t_s`.
    pub fn set_mode(&mut self, mode: FlightMode, t_s: f64) {
        if mode == FlightMode::Offboard && self.mode != mode {
            self.offboard_since_s = t_s;
        }
        self.mode = mode;
    }

    /// A SET_ATTITUDE_TARGET arrived at `t_s`.
    pub fn on_setpoint(&mut self, r: Received) {
        if self.mode != FlightMode::Offboard {
            self.setpoints_outside_offboard += 1;
        }
        self.setpoint = Some(r);
    }

    /// Hold's (or Land's, descending at `v_down`) command.
    fn hold(&self, x: &PilotInput, v_down_m_s: f64) -> PilotCommand {
        let p = &self.params;
        let v = x.vel_ned_m_s;
        let tilt = |a: f64| a.clamp(-MAX_TILT_RAD, MAX_TILT_RAD);
        PilotCommand {
            thrust_n: p.mass_kg * (p.gravity_m_s2 + K_1_S * (v.z - v_down_m_s)),
            attitude_sp_rad: V3::new(
                tilt(-K_1_S * v.y / p.gravity_m_s2),
                tilt(K_1_S * v.x / p.gravity_m_s2),
                0.0,
            ),
        }
    }

    /// This step's command.
    pub fn command(&mut self, x: &PilotInput) -> PilotCommand {
        if !self.armed {
            return PilotCommand {
                thrust_n: 0.0,
                attitude_sp_rad: V3::zeros(),
            };
        }
        if self.mode == FlightMode::Offboard {
            // The timeout runs from the first setpoint after entering (ArduPilot's GUIDED; PX4
            // refuses the switch without a stream, module doc).
            let fresh = self.setpoint.filter(|s| s.t_s >= self.offboard_since_s);
            match fresh {
                Some(s) if x.t_s - s.t_s > self.params.offboard_loss_s => {
                    self.mode = FlightMode::Hold;
                }
                Some(s) => {
                    if let Some(c) = self.offboard(&s) {
                        return c;
                    }
                }
                None => {}
            }
        }
        if self.mode == FlightMode::Offboard {
            // Entered, no (usable) setpoint yet: hold until one comes.
            return self.hold(x, 0.0);
        }
        match self.mode {
            FlightMode::Land => self.hold(x, self.params.land_speed_m_s),
            _ => self.hold(x, 0.0),
        }
    }

    fn offboard(&self, s: &Received) -> Option<PilotCommand> {
        let [w, i, j, k] = s.q_wxyz.map(f64::from);
        let q = nalgebra::Quaternion::new(w, i, j, k);
        let n = q.norm();
        if !(n > 0.5 && n < 1.5 && f64::from(s.thrust).is_finite()) {
            return None;
        }
        let (r, p, y) = nalgebra::UnitQuaternion::from_quaternion(q).euler_angles();
        let t = f64::from(s.thrust).clamp(0.0, 1.0);
        let hover_n = self.params.mass_kg * self.params.gravity_m_s2;
        Some(PilotCommand {
            thrust_n: hover_n * t / self.params.hover_normalized,
            attitude_sp_rad: V3::new(r, p, y),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> AutopilotParams {
        AutopilotParams {
            mass_kg: 94.0,
            gravity_m_s2: 9.8,
            hover_normalized: 0.5,
            offboard_loss_s: 0.5,
            land_speed_m_s: 0.5,
            offboard_needs_stream: false,
        }
    }

    fn input(t_s: f64) -> PilotInput {
        PilotInput {
            t_s,
            imu: None,
            pos_ned_m: V3::new(0.0, 0.0, -10.0),
            vel_ned_m_s: V3::new(1.0, 0.0, 0.2),
            measurements: None,
        }
    }

    #[test]
    fn with_px4s_check_offboard_is_entered_only_over_a_live_setpoint_stream() {
        let mut a = Autopilot::new(AutopilotParams {
            offboard_needs_stream: true,
            ..params()
        });
        assert!(!a.may_enter(FlightMode::Offboard, 1.0), "no setpoint yet");
        assert!(a.may_enter(FlightMode::Land, 1.0));
        a.on_setpoint(Received {
            t_s: 1.0,
            q_wxyz: [1.0, 0.0, 0.0, 0.0],
            thrust: 0.5,
        });
        assert!(a.may_enter(FlightMode::Offboard, 1.4));
        assert!(
            !a.may_enter(FlightMode::Offboard, 1.6),
            "the stream stopped 0.6 s ago"
        );
        assert!(Autopilot::new(params()).may_enter(FlightMode::Offboard, 0.0));
    }

    #[test]
    fn offboard_flies_fresh_setpoints_and_falls_back_to_hold() {
        let mut a = Autopilot::new(params());
        // Hold brakes: pitch up against +x, more thrust against the descent
        let c = a.command(&input(0.0));
        assert!(c.attitude_sp_rad.y > 0.0 && c.thrust_n > 94.0 * 9.8);
        // A setpoint in Hold is counted, not flown
        let sp = Received {
            t_s: 0.0,
            q_wxyz: [1.0, 0.0, 0.0, 0.0],
            thrust: 0.6,
        };
        a.on_setpoint(sp);
        assert_eq!(a.setpoints_outside_offboard, 1);
        a.set_mode(FlightMode::Offboard, 0.9);
        // Entered without a setpoint yet: holds, still Offboard
        let _ = a.command(&input(0.95));
        assert_eq!(a.mode, FlightMode::Offboard);
        a.on_setpoint(Received { t_s: 1.0, ..sp });
        let c = a.command(&input(1.2));
        assert!((c.thrust_n - 94.0 * 9.8 * 1.2).abs() < 1e-3 && c.attitude_sp_rad.norm() < 1e-9);
        // Stale: back to Hold
        let _ = a.command(&input(1.6));
        assert_eq!(a.mode, FlightMode::Hold);
        assert_eq!(
            FlightMode::of_custom_mode(FlightMode::Land.custom_mode()),
            Some(FlightMode::Land)
        );
        assert_eq!(
            FlightMode::of_custom_mode(6 << 16),
            Some(FlightMode::Offboard)
        );
    }
}
