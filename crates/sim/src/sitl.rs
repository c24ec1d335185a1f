//! The simulated vehicle flown by an autopilot outside the simulator (software in the loop):
//! each controller step the simulator tells an [`ExternalPilot`] what the vehicle's sensors
//! measured and flies the thrust and attitude setpoint it answers with through the attitude
//! loop of eq (23), as an autopilot's attitude controller does. The camera's frames go to the
//! run's vision layer ([`crate::sensors::FrameVision`]), which may ship them anywhere.
//!
//! The `ofsitl` crate is such a pilot: the autopilot's side of MAVLink (heartbeat, attitude,
//! IMU, modes, SET_ATTITUDE_TARGET) for a companion-computer runtime.

use crate::scenario::CAPACITY;
use crate::sensors::ImuSample;
use crate::vehicle::V3;
use ofcore::controller::Measurements;

/// What the vehicle measured in a controller step, and its true state (an autopilot's own
/// estimate: its GPS and barometer, for its hold and land modes and LOCAL_POSITION_NED).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PilotInput {
    /// Simulation time (the autopilot's time since boot), s.
    pub t_s: f64,
    /// The IMU of this step, if one arrived.
    pub imu: Option<ImuSample>,
    /// Position, NED, m.
    pub pos_ned_m: V3,
    /// Velocity, NED, m/s.
    pub vel_ned_m_s: V3,
    /// What the simulator's own controller would be given this step (the flow, the target,
    /// the obstacles, with their ages, after the scenario's faults and latencies), when the
    /// pilot [asks for it](ExternalPilot::wants_measurements).
    pub measurements: Option<Measurements<CAPACITY>>,
}

/// What the pilot commands for the next controller step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PilotCommand {
    /// Collective thrust, N.
    pub thrust_n: f64,
    /// Attitude setpoint `(phi, theta, psi)`, rad (ZYX).
    pub attitude_sp_rad: V3,
}

/// An autopilot outside the simulator.
pub trait ExternalPilot {
    /// This step's measurements in, the command out.
    fn step(&mut self, input: &PilotInput) -> PilotCommand;
    /// Whether [`PilotInput::measurements`] is filled. Measuring takes the samples out of the
    /// sensors' latency queues (and draws a non-frame sensor's jitter), as the simulator's
    /// controller does; a pilot that measures for itself (a companion computer with the
    /// frames) leaves it false.
    fn wants_measurements(&self) -> bool {
        false
    }
}
