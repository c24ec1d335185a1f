//! Vehicle parameters: the Yamaha RMAX, with a unit and a source for every number.

use serde::{Deserialize, Serialize};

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

impl VehicleParams {
    /// Check the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |x: f64| x > 0.0 && x.is_finite();
        let nonneg = |x: f64| x >= 0.0 && x.is_finite();
        if !pos(self.mass_kg) {
            return Err("vehicle.mass_kg must be positive".into());
        }
        if !self.inertia_kg_m2.iter().all(|j| pos(*j)) {
            return Err("vehicle.inertia_kg_m2 must be positive".into());
        }
        let [a, b, c] = self.inertia_kg_m2;
        if a + b < c || b + c < a || a + c < b {
            return Err(
                "vehicle.inertia_kg_m2 breaks the triangle inequality of a rigid body".into(),
            );
        }
        if !pos(self.max_thrust_n) || !self.max_torque_nm.iter().all(|t| pos(*t)) {
            return Err("vehicle.max_thrust_n and max_torque_nm must be positive".into());
        }
        if !nonneg(self.thrust_time_constant_s) || !nonneg(self.torque_time_constant_s) {
            return Err("vehicle time constants must be non-negative".into());
        }
        if !nonneg(self.drag_n_per_m2_s2) {
            return Err("vehicle.drag_n_per_m2_s2 must be non-negative".into());
        }
        Ok(())
    }
}
