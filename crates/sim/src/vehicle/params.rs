//! Vehicle parameters: the Yamaha RMAX, with a unit and a source for every number.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The rigid body and its actuators.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Mass, kg. Yamaha RMAX at maximum take-off weight: 94 kg (GUIDE section 4).
    pub mass_kg: f64,
    /// Principal inertia (roll, pitch, yaw), kg m^2. **Assumption**, estimated from geometry:
    /// `ofcore::attitude_loop::RMAX_INERTIA_ESTIMATE_KG_M2` (derivation there).
    pub inertia_kg_m2: [f64; 3],
    /// Largest rotor thrust, N. **Assumption**: 1.6 g at 94 kg (1500 N), the same figure the
    /// controller's command limits use.
    pub max_thrust_n: f64,
    /// Largest torque per axis, N m. **Assumption**: 300 N m, enough for 4 rad/s^2 in pitch.
    pub max_torque_nm: [f64; 3],
    /// Thrust lag, s (first order). **Assumption**: 0.1 s (collective pitch and rotor inflow of
    /// a full-size rotor; no public figure). 0 makes it instantaneous.
    pub thrust_time_constant_s: f64,
    /// Torque lag, s (first order). **Assumption**: 0.05 s (swashplate servos and flapping).
    pub torque_time_constant_s: f64,
    /// Quadratic drag, N/(m/s)^2, on the air-relative velocity. **Assumption**: 0.5 rho Cd A with
    /// rho 1.225 kg/m^3, Cd 1, A 0.6 m^2: 0.37. Off (0) in the paper's scenarios.
    pub drag_n_per_m2_s2: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        let j = ofcore::attitude_loop::RMAX_INERTIA_ESTIMATE_KG_M2;
        Self {
            mass_kg: 94.0,
            inertia_kg_m2: [f64::from(j[0]), f64::from(j[1]), f64::from(j[2])],
            max_thrust_n: 1500.0,
            max_torque_nm: [300.0, 300.0, 300.0],
            thrust_time_constant_s: 0.1,
            torque_time_constant_s: 0.05,
            drag_n_per_m2_s2: 0.0,
        }
    }
}

/// What is wrong with a vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleError {
    /// `mass_kg` is not a positive finite number.
    Mass,
    /// An inertia is not a positive finite number.
    Inertia,
    /// The inertia breaks the triangle inequality of a rigid body.
    InertiaTriangle,
    /// `max_thrust_n` or a `max_torque_nm` is not a positive finite number.
    Limits,
    /// `thrust_time_constant_s` is negative or not finite.
    ThrustTimeConstant,
    /// `torque_time_constant_s` is negative or not finite.
    TorqueTimeConstant,
    /// `drag_n_per_m2_s2` is negative or not finite.
    Drag,
}

impl VehicleError {
    /// The key, as in a scenario's `[vehicle]` table.
    pub fn key(&self) -> &'static str {
        match self {
            Self::Mass => "mass_kg",
            Self::Inertia | Self::InertiaTriangle => "inertia_kg_m2",
            Self::Limits => "max_thrust_n",
            Self::ThrustTimeConstant => "thrust_time_constant_s",
            Self::TorqueTimeConstant => "torque_time_constant_s",
            Self::Drag => "drag_n_per_m2_s2",
        }
    }
}

impl fmt::Display for VehicleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Mass => "mass_kg must be a positive finite number",
            Self::Inertia => "inertia_kg_m2 must be positive and finite",
            Self::InertiaTriangle => "inertia_kg_m2 breaks the triangle inequality of a rigid body",
            Self::Limits => "max_thrust_n and max_torque_nm must be positive and finite",
            Self::ThrustTimeConstant => "thrust_time_constant_s must be non-negative and finite",
            Self::TorqueTimeConstant => "torque_time_constant_s must be non-negative and finite",
            Self::Drag => "drag_n_per_m2_s2 must be non-negative and finite",
        })
    }
}

impl std::error::Error for VehicleError {}

impl VehicleParams {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), VehicleError> {
        let pos = |x: f64| x > 0.0 && x.is_finite();
        let nonneg = |x: f64| x >= 0.0 && x.is_finite();
        if !pos(self.mass_kg) {
            return Err(VehicleError::Mass);
        }
        if !self.inertia_kg_m2.iter().all(|j| pos(*j)) {
            return Err(VehicleError::Inertia);
        }
        let [a, b, c] = self.inertia_kg_m2;
        if a + b < c || b + c < a || a + c < b {
            return Err(VehicleError::InertiaTriangle);
        }
        if !pos(self.max_thrust_n) || !self.max_torque_nm.iter().all(|t| pos(*t)) {
            return Err(VehicleError::Limits);
        }
        if !nonneg(self.thrust_time_constant_s) {
            return Err(VehicleError::ThrustTimeConstant);
        }
        if !nonneg(self.torque_time_constant_s) {
            return Err(VehicleError::TorqueTimeConstant);
        }
        if !nonneg(self.drag_n_per_m2_s2) {
            return Err(VehicleError::Drag);
        }
        Ok(())
    }
}
