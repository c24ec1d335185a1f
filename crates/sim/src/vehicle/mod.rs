//! The vehicle: the rigid body of eq (1) with its actuators ([`RigidBody`]), its parameters
//! ([`VehicleParams`]), and the model that flies ([`Vehicle`]: the rigid body with its attitude
//! loop, or the ideal-attitude model of the paper's translational dynamics (2)).

mod params;
mod rigid_body;

pub use params::{VehicleError, VehicleParams};
pub use rigid_body::{ActuatorCommand, RigidBody, VehicleState};

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A 3-vector of f64.
pub type V3 = Vector3<f64>;

/// Which vehicle model flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum VehicleModel {
    /// The rigid body of eq (1) with the attitude loop (23) and actuator lags.
    #[default]
    RigidBody,
    /// The attitude and thrust follow their setpoints at once: the translational dynamics (2).
    IdealAttitude,
}

/// A vehicle model with its body: how the controller's commands move the state.
#[derive(Debug, Clone)]
pub struct Vehicle {
    model: VehicleModel,
    body: RigidBody,
}

impl Vehicle {
    /// The model `model` of a body with `params` under `gravity_m_s2`.
    pub fn new(model: VehicleModel, params: VehicleParams, gravity_m_s2: f64) -> Self {
        Self {
            model,
            body: RigidBody::new(params, gravity_m_s2),
        }
    }

    /// The body.
    pub fn body(&self) -> &RigidBody {
        &self.body
    }

    /// A new command at a controller step: the ideal-attitude model takes the attitude
    /// setpoint (roll, pitch, yaw, rad) and the thrust at once; the rigid body waits for its
    /// actuators.
    pub fn on_command(&self, state: &mut VehicleState, cmd: &ActuatorCommand, sp_rpy_rad: &V3) {
        if self.model == VehicleModel::IdealAttitude {
            state.q_body_to_ned =
                UnitQuaternion::from_euler_angles(sp_rpy_rad.x, sp_rpy_rad.y, sp_rpy_rad.z);
            state.omega_body_rad_s = V3::zeros();
            state.thrust_n = cmd.thrust_n;
        }
    }

    /// One physics step of `dt_s` with the command held. The ideal-attitude model keeps its
    /// attitude and flies the clamped thrust, without torque.
    pub fn step(
        &self,
        state: &VehicleState,
        cmd: &ActuatorCommand,
        wind_ned_m_s: &V3,
        dt_s: f64,
    ) -> VehicleState {
        match self.model {
            VehicleModel::RigidBody => self.body.step(state, cmd, wind_ned_m_s, dt_s),
            VehicleModel::IdealAttitude => {
                let cmd = ActuatorCommand {
                    thrust_n: cmd.thrust_n,
                    torque_body_nm: V3::zeros(),
                };
                let mut next = self.body.step(state, &cmd, wind_ned_m_s, dt_s);
                next.q_body_to_ned = state.q_body_to_ned;
                next.omega_body_rad_s = V3::zeros();
                next.thrust_n = cmd.thrust_n.clamp(0.0, self.body.params().max_thrust_n);
                next
            }
        }
    }
}
