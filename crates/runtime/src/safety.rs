//! What the runtime may send, step by step: the offboard state machine and its watchdogs, as
//! PX4 offboard users expect them.
//!
//! ```text
//!  Standby ──(armed and OFFBOARD/GUIDED, link, IMU)──► Active ──(watchdog)──► Hover ──(hover_then_land_s)──► Handback
//!     ▲                                                  │                     │ (cause cleared, 1 s)            │
//!     └───────────(mode changed, disarmed, link lost: nothing is sent)─────────┴──────────── Active ◄───────────┘
//! ```
//!
//! * **Standby**: nothing is sent until the vehicle is armed and in OFFBOARD (PX4) or GUIDED
//!   (ArduPilot), the link alive and the IMU and the frames fresh. Leaving that mode, disarming or losing the
//!   link returns here from any state at once: not a single setpoint more. One exception, off
//!   unless `prime_offboard` is set: PX4 takes the switch to OFFBOARD only while setpoints
//!   already arrive, so while armed, not in OFFBOARD, with the link, the IMU and the frames
//!   live, the runtime streams the vehicle's own attitude at hover thrust (PX4 ignores it
//!   outside OFFBOARD; at the switch it holds the attitude the vehicle has).
//! * **Active**: ofcore's command, every step.
//! * **Hover**: a watchdog fired (no frame for `frame_timeout_s`, no IMU for `imu_timeout_s`,
//!   `max_failed_estimates` failed estimates in a row, not counting those ofcore flies through
//!   on the target's flow, the altitude or speed envelope): ofcore's
//!   hover from the step it fired (its `Mode::Hover`: braking on the flow; without flow its
//!   climb then level hover; without attitude the level setpoint at hover thrust). If its cause clears for a second the
//!   runtime flies on; after `hover_then_land_s` it sends one land request (MAV_CMD_NAV_LAND)
//!   and hands the vehicle back.
//! * **Handback**: nothing more is sent until the pilot re-engages OFFBOARD (a mode change
//!   through Standby).

use crate::config::Safety;
use std::fmt;

/// Why a watchdog fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// No frame for `frame_timeout_s`.
    NoFrames,
    /// No IMU for `imu_timeout_s`.
    NoImu,
    /// `max_failed_estimates` failed flow estimates in a row.
    FailedEstimates,
    /// Above `max_altitude_m`.
    Altitude,
    /// Faster than `max_speed_m_s`.
    Speed,
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NoFrames => "no frames",
            Self::NoImu => "no IMU",
            Self::FailedEstimates => "failed estimates",
            Self::Altitude => "altitude envelope",
            Self::Speed => "speed envelope",
        })
    }
}

/// The state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum State {
    /// Not engaged: nothing sent.
    Standby,
    /// Flying ofcore's command.
    Active,
    /// Holding a level hover since `since_s` for `cause`.
    Hover {
        /// What fired.
        cause: Cause,
        /// When, s (the runtime's clock).
        since_s: f64,
        /// Since when the cause has been clear, s.
        clear_since_s: Option<f64>,
    },
    /// The land request went out; nothing sent until re-engaged.
    Handback,
}

impl State {
    /// Its name in the log.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Standby => "standby",
            Self::Active => "active",
            Self::Hover { .. } => "hover",
            Self::Handback => "handback",
        }
    }
}

/// What the runtime knows this step, times in s on its own clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Now.
    pub now_s: f64,
    /// The vehicle is armed.
    pub armed: bool,
    /// It is in OFFBOARD (or GUIDED).
    pub offboard: bool,
    /// Time since the autopilot's last heartbeat.
    pub since_heartbeat_s: f64,
    /// Time since the last IMU (attitude) sample.
    pub since_imu_s: f64,
    /// Time since the last frame.
    pub since_frame_s: f64,
    /// Failed estimates in a row (those ofcore flew through on the target's flow not counted).
    pub failed_estimates: u32,
    /// Altitude above the start's ground, m, when known.
    pub altitude_m: Option<f64>,
    /// Speed, m/s, when known.
    pub speed_m_s: Option<f64>,
}

/// What to send this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Nothing.
    Nothing,
    /// ofcore's setpoint.
    Command,
    /// The level hover setpoint.
    Hover,
    /// The land request (once), then nothing.
    Land,
    /// Standby's priming setpoint (`prime_offboard`): the vehicle's attitude, hover thrust.
    Prime,
}

/// How long a cleared cause must stay clear before flying on, s.
pub const CLEAR_FOR_S: f64 = 1.0;

/// The watchdog that fires first this step, if any.
pub fn watchdog(s: &Safety, x: &Inputs) -> Option<Cause> {
    [
        (x.since_imu_s > s.imu_timeout_s, Cause::NoImu),
        (x.since_frame_s > s.frame_timeout_s, Cause::NoFrames),
        (
            x.failed_estimates >= s.max_failed_estimates,
            Cause::FailedEstimates,
        ),
        (
            x.altitude_m.is_some_and(|a| a > s.max_altitude_m),
            Cause::Altitude,
        ),
        (
            x.speed_m_s.is_some_and(|v| v > s.max_speed_m_s),
            Cause::Speed,
        ),
    ]
    .into_iter()
    .find(|(fired, _)| *fired)
    .map(|(_, c)| c)
}

/// One step of the state machine: the next state and what to send.
pub fn step(state: State, s: &Safety, x: &Inputs) -> (State, Action) {
    let link = x.since_heartbeat_s <= s.link_timeout_s;
    let live = x.since_imu_s <= s.imu_timeout_s && x.since_frame_s <= s.frame_timeout_s;
    if !(x.armed && x.offboard && link) {
        let prime = s.prime_offboard && x.armed && !x.offboard && link && live;
        return (
            State::Standby,
            if prime {
                Action::Prime
            } else {
                Action::Nothing
            },
        );
    }
    let fired = watchdog(s, x);
    match (state, fired) {
        // Engage only with every input live (not into a watchdog's hover).
        (State::Standby, _) if !live => (State::Standby, Action::Nothing),
        (State::Standby | State::Active, None) => (State::Active, Action::Command),
        (State::Standby | State::Active, Some(cause)) => (
            State::Hover {
                cause,
                since_s: x.now_s,
                clear_since_s: None,
            },
            Action::Hover,
        ),
        (State::Hover { since_s, .. }, _) if x.now_s - since_s >= s.hover_then_land_s => {
            (State::Handback, Action::Land)
        }
        (State::Hover { cause, since_s, .. }, Some(_)) => (
            State::Hover {
                cause,
                since_s,
                clear_since_s: None,
            },
            Action::Hover,
        ),
        (
            State::Hover {
                cause,
                since_s,
                clear_since_s,
            },
            None,
        ) => {
            let clear = clear_since_s.unwrap_or(x.now_s);
            if x.now_s - clear >= CLEAR_FOR_S {
                (State::Active, Action::Command)
            } else {
                let next = State::Hover {
                    cause,
                    since_s,
                    clear_since_s: Some(clear),
                };
                (next, Action::Hover)
            }
        }
        (State::Handback, _) => (State::Handback, Action::Nothing),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(now_s: f64) -> Inputs {
        Inputs {
            now_s,
            armed: true,
            offboard: true,
            since_heartbeat_s: 0.1,
            since_imu_s: 0.005,
            since_frame_s: 0.02,
            failed_estimates: 0,
            altitude_m: Some(10.0),
            speed_m_s: Some(1.0),
        }
    }

    #[test]
    fn the_priming_stream_runs_only_when_asked_armed_outside_offboard_with_every_input_live() {
        let prime = Safety {
            prime_offboard: true,
            ..Safety::default()
        };
        let outside = Inputs {
            offboard: false,
            ..ok(0.0)
        };
        assert_eq!(step(State::Standby, &prime, &outside).1, Action::Prime);
        assert_eq!(
            step(State::Standby, &Safety::default(), &outside).1,
            Action::Nothing
        );
        for x in [
            Inputs {
                armed: false,
                ..outside
            },
            Inputs {
                since_frame_s: 1.0,
                ..outside
            },
            Inputs {
                since_imu_s: 1.0,
                ..outside
            },
            Inputs {
                since_heartbeat_s: 5.0,
                ..outside
            },
        ] {
            assert_eq!(
                step(State::Standby, &prime, &x),
                (State::Standby, Action::Nothing),
                "{x:?}"
            );
        }
        // In OFFBOARD: ofcore's command, as without priming
        assert_eq!(
            step(State::Standby, &prime, &ok(0.0)),
            (State::Active, Action::Command)
        );
        // Leaving OFFBOARD mid-flight: at once back to Standby's priming, no command
        assert_eq!(
            step(State::Active, &prime, &outside),
            (State::Standby, Action::Prime)
        );
    }

    #[test]
    fn nothing_is_sent_unless_armed_in_offboard_with_a_link() {
        let s = Safety::default();
        for x in [
            Inputs {
                armed: false,
                ..ok(0.0)
            },
            Inputs {
                offboard: false,
                ..ok(0.0)
            },
            Inputs {
                since_heartbeat_s: 2.0,
                ..ok(0.0)
            },
            Inputs {
                since_imu_s: 1.0,
                ..ok(0.0)
            },
            Inputs {
                since_frame_s: f64::INFINITY,
                ..ok(0.0)
            },
        ] {
            assert_eq!(
                step(State::Standby, &s, &x),
                (State::Standby, Action::Nothing)
            );
        }
        assert_eq!(
            step(State::Standby, &s, &ok(0.0)),
            (State::Active, Action::Command)
        );
        // A mode change mid-flight: nothing more at once, from any state
        let away = Inputs {
            offboard: false,
            ..ok(1.0)
        };
        let hover = State::Hover {
            cause: Cause::NoFrames,
            since_s: 0.5,
            clear_since_s: None,
        };
        for st in [State::Active, hover, State::Handback] {
            assert_eq!(step(st, &s, &away), (State::Standby, Action::Nothing));
        }
    }

    #[test]
    fn every_watchdog_hovers_at_once_then_lands_or_flies_on() {
        let s = Safety::default();
        let cases = [
            (
                Inputs {
                    since_frame_s: 0.3,
                    ..ok(5.0)
                },
                Cause::NoFrames,
            ),
            (
                Inputs {
                    since_imu_s: 0.2,
                    ..ok(5.0)
                },
                Cause::NoImu,
            ),
            (
                Inputs {
                    failed_estimates: 100,
                    ..ok(5.0)
                },
                Cause::FailedEstimates,
            ),
            (
                Inputs {
                    altitude_m: Some(41.0),
                    ..ok(5.0)
                },
                Cause::Altitude,
            ),
            (
                Inputs {
                    speed_m_s: Some(9.0),
                    ..ok(5.0)
                },
                Cause::Speed,
            ),
        ];
        for (x, cause) in cases {
            let (st, a) = step(State::Active, &s, &x);
            assert_eq!(a, Action::Hover, "{cause}");
            assert!(matches!(st, State::Hover { cause: c, .. } if c == cause));
            // Still failing: hover, then after hover_then_land_s one land request
            let (st2, a2) = step(st, &s, &Inputs { now_s: 7.9, ..x });
            assert_eq!(a2, Action::Hover);
            let (st3, a3) = step(st2, &s, &Inputs { now_s: 8.0, ..x });
            assert_eq!((st3, a3), (State::Handback, Action::Land));
            assert_eq!(step(st3, &s, &ok(8.1)), (State::Handback, Action::Nothing));
        }
        // A cause that clears for a second: fly on
        let (st, _) = step(
            State::Active,
            &s,
            &Inputs {
                since_frame_s: 0.3,
                ..ok(5.0)
            },
        );
        let (st, a) = step(st, &s, &ok(5.2));
        assert_eq!(a, Action::Hover);
        let (_, a) = step(st, &s, &ok(6.2));
        assert_eq!(a, Action::Command);
    }
}
