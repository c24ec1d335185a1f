//! The vehicle: a 6-DOF rigid body, eq (1), with first-order actuator lags, integrated by a
//! fixed-step RK4. The attitude is a unit quaternion, renormalised after every step (so `R`
//! stays orthonormal to rounding).
//!
//! ```text
//! xi_dot = v
//! m v_dot = -T R e_3 + m g e_3 + F_drag          (thrust along -e_z^b; GUIDE section 1)
//! q_dot = q (x) (0, Omega) / 2                   (R_dot = R sk(Omega))
//! J Omega_dot = -Omega x J Omega + Gamma
//! T_dot = (T_cmd - T) / tau_T,  Gamma_dot = (Gamma_cmd - Gamma) / tau_Gamma
//! ```

use super::params::VehicleParams;
use super::V3;
use nalgebra::{Quaternion, SVector, UnitQuaternion};

/// Index layout of the packed state.
const POS: usize = 0;
const VEL: usize = 3;
const QUAT: usize = 6; // w, x, y, z
const OMEGA: usize = 10;
const THRUST: usize = 13;
const TORQUE: usize = 14;
const DIM: usize = 17;

type Packed = SVector<f64, DIM>;

/// The vehicle's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// Position of the centre of mass, NED, m.
    pub pos_ned_m: V3,
    /// Velocity, NED, m/s.
    pub vel_ned_m_s: V3,
    /// Attitude, body (FRD) to NED.
    pub q_body_to_ned: UnitQuaternion<f64>,
    /// Body rates, rad/s.
    pub omega_body_rad_s: V3,
    /// Rotor thrust (actuator state), N.
    pub thrust_n: f64,
    /// Torque (actuator state), body, N m.
    pub torque_body_nm: V3,
}

impl VehicleState {
    /// At rest at `pos`, level, hovering: the thrust equals the weight so that a hover start
    /// does not drop.
    pub fn hovering(pos_ned_m: V3, params: &VehicleParams, gravity_m_s2: f64) -> Self {
        Self {
            pos_ned_m,
            vel_ned_m_s: V3::zeros(),
            q_body_to_ned: UnitQuaternion::identity(),
            omega_body_rad_s: V3::zeros(),
            thrust_n: params.mass_kg * gravity_m_s2,
            torque_body_nm: V3::zeros(),
        }
    }

    fn pack(&self) -> Packed {
        let mut s = Packed::zeros();
        s.fixed_rows_mut::<3>(POS).copy_from(&self.pos_ned_m);
        s.fixed_rows_mut::<3>(VEL).copy_from(&self.vel_ned_m_s);
        let q = self.q_body_to_ned.quaternion();
        s[QUAT] = q.w;
        s[QUAT + 1] = q.i;
        s[QUAT + 2] = q.j;
        s[QUAT + 3] = q.k;
        s.fixed_rows_mut::<3>(OMEGA)
            .copy_from(&self.omega_body_rad_s);
        s[THRUST] = self.thrust_n;
        s.fixed_rows_mut::<3>(TORQUE)
            .copy_from(&self.torque_body_nm);
        s
    }

    fn unpack(s: &Packed) -> Self {
        Self {
            pos_ned_m: s.fixed_rows::<3>(POS).into(),
            vel_ned_m_s: s.fixed_rows::<3>(VEL).into(),
            q_body_to_ned: UnitQuaternion::new_normalize(Quaternion::new(
                s[QUAT],
                s[QUAT + 1],
                s[QUAT + 2],
                s[QUAT + 3],
            )),
            omega_body_rad_s: s.fixed_rows::<3>(OMEGA).into(),
            thrust_n: s[THRUST],
            torque_body_nm: s.fixed_rows::<3>(TORQUE).into(),
        }
    }

    /// Height of the centre of mass above the ground, m.
    pub fn height_m(&self) -> f64 {
        -self.pos_ned_m.z
    }
}

/// Commands held over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorCommand {
    /// Thrust command, N (clamped to `[0, max_thrust_n]`).
    pub thrust_n: f64,
    /// Torque command, body, N m (clamped per axis to `max_torque_nm`).
    pub torque_body_nm: V3,
}

/// The rigid body with its parameters.
#[derive(Debug, Clone)]
pub struct RigidBody {
    params: VehicleParams,
    gravity_m_s2: f64,
    inertia: V3,
    inertia_inv: V3,
}

impl RigidBody {
    /// A body with `params` under gravity `gravity_m_s2`.
    pub fn new(params: VehicleParams, gravity_m_s2: f64) -> Self {
        let inertia = V3::from(params.inertia_kg_m2);
        Self {
            params,
            gravity_m_s2,
            inertia,
            inertia_inv: inertia.map(|j| 1.0 / j),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    fn clamp(&self, cmd: &ActuatorCommand) -> (f64, V3) {
        let t = if cmd.thrust_n.is_finite() {
            cmd.thrust_n.clamp(0.0, self.params.max_thrust_n)
        } else {
            0.0
        };
        let m = V3::from(self.params.max_torque_nm);
        let g = V3::from_fn(|i, _| {
            let x = cmd.torque_body_nm[i];
            if x.is_finite() {
                x.clamp(-m[i], m[i])
            } else {
                0.0
            }
        });
        (t, g)
    }

    #[inline]
    fn derivative(&self, s: &Packed, t_cmd: f64, g_cmd: &V3, wind_ned: &V3) -> Packed {
        let p = &self.params;
        let (w, x, y, z) = (s[QUAT], s[QUAT + 1], s[QUAT + 2], s[QUAT + 3]);
        let inv_n2 = 1.0 / (w * w + x * x + y * y + z * z);
        // Third column of R (R e_3), from the (not necessarily unit) quaternion.
        let r_e3 = V3::new(
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            w * w - x * x - y * y + z * z,
        ) * inv_n2;
        let vel: V3 = s.fixed_rows::<3>(VEL).into();
        let omega: V3 = s.fixed_rows::<3>(OMEGA).into();
        let thrust = s[THRUST];
        let torque: V3 = s.fixed_rows::<3>(TORQUE).into();
        let mut acc = -r_e3 * (thrust / p.mass_kg) + V3::new(0.0, 0.0, self.gravity_m_s2);
        if p.drag_n_per_m2_s2 > 0.0 {
            let air = vel - wind_ned;
            acc -= air * (air.norm() * p.drag_n_per_m2_s2 / p.mass_kg);
        }
        let j_omega = self.inertia.component_mul(&omega);
        let omega_dot = (torque - omega.cross(&j_omega)).component_mul(&self.inertia_inv);
        let (ox, oy, oz) = (omega.x, omega.y, omega.z);
        let mut d = Packed::zeros();
        d.fixed_rows_mut::<3>(POS).copy_from(&vel);
        d.fixed_rows_mut::<3>(VEL).copy_from(&acc);
        d[QUAT] = 0.5 * (-x * ox - y * oy - z * oz);
        d[QUAT + 1] = 0.5 * (w * ox + y * oz - z * oy);
        d[QUAT + 2] = 0.5 * (w * oy - x * oz + z * ox);
        d[QUAT + 3] = 0.5 * (w * oz + x * oy - y * ox);
        d.fixed_rows_mut::<3>(OMEGA).copy_from(&omega_dot);
        d[THRUST] = if p.thrust_time_constant_s > 0.0 {
            (t_cmd - thrust) / p.thrust_time_constant_s
        } else {
            0.0
        };
        if p.torque_time_constant_s > 0.0 {
            d.fixed_rows_mut::<3>(TORQUE)
                .copy_from(&((g_cmd - torque) / p.torque_time_constant_s));
        }
        d
    }

    /// One RK4 step of `dt_s` with the command held. A zero time constant sets that actuator
    /// to its (clamped) command at the start of the step.
    pub fn step(
        &self,
        state: &VehicleState,
        cmd: &ActuatorCommand,
        wind_ned_m_s: &V3,
        dt_s: f64,
    ) -> VehicleState {
        let (t_cmd, g_cmd) = self.clamp(cmd);
        let mut s = state.pack();
        if self.params.thrust_time_constant_s <= 0.0 {
            s[THRUST] = t_cmd;
        }
        if self.params.torque_time_constant_s <= 0.0 {
            s.fixed_rows_mut::<3>(TORQUE).copy_from(&g_cmd);
        }
        let k1 = self.derivative(&s, t_cmd, &g_cmd, wind_ned_m_s);
        let k2 = self.derivative(&(s + k1 * (0.5 * dt_s)), t_cmd, &g_cmd, wind_ned_m_s);
        let k3 = self.derivative(&(s + k2 * (0.5 * dt_s)), t_cmd, &g_cmd, wind_ned_m_s);
        let k4 = self.derivative(&(s + k3 * dt_s), t_cmd, &g_cmd, wind_ned_m_s);
        let next = s + (k1 + (k2 + k3) * 2.0 + k4) * (dt_s / 6.0);
        VehicleState::unpack(&next)
    }

    /// Kinetic energy, J (translational plus rotational).
    pub fn kinetic_energy_j(&self, s: &VehicleState) -> f64 {
        0.5 * self.params.mass_kg * s.vel_ned_m_s.norm_squared()
            + 0.5
                * s.omega_body_rad_s
                    .dot(&self.inertia.component_mul(&s.omega_body_rad_s))
    }

    /// Angular momentum about the centre of mass in NED, kg m^2/s.
    pub fn angular_momentum_ned(&self, s: &VehicleState) -> V3 {
        s.q_body_to_ned * self.inertia.component_mul(&s.omega_body_rad_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body(lag: bool) -> RigidBody {
        let mut p = VehicleParams::default();
        if !lag {
            p.thrust_time_constant_s = 0.0;
            p.torque_time_constant_s = 0.0;
        }
        RigidBody::new(p, 9.80665)
    }

    #[test]
    fn free_fall_matches_the_closed_form() {
        let b = body(false);
        let mut s = VehicleState::hovering(V3::new(1.0, 2.0, -100.0), b.params(), 9.80665);
        s.vel_ned_m_s = V3::new(3.0, 0.0, -2.0);
        let cmd = ActuatorCommand::default();
        for _ in 0..3000 {
            s = b.step(&s, &cmd, &V3::zeros(), 0.001);
        }
        let t = 3.0;
        let expected = V3::new(1.0 + 3.0 * t, 2.0, -100.0 - 2.0 * t + 0.5 * 9.80665 * t * t);
        assert!(
            (s.pos_ned_m - expected).norm() < 1e-9,
            "{:?}",
            s.pos_ned_m - expected
        );
    }

    #[test]
    fn pure_torque_about_each_principal_axis() {
        let b = body(false);
        for axis in 0..3 {
            let mut s = VehicleState::hovering(V3::new(0.0, 0.0, -50.0), b.params(), 9.80665);
            let mut cmd = ActuatorCommand {
                thrust_n: s.thrust_n,
                ..Default::default()
            };
            cmd.torque_body_nm[axis] = 20.0;
            let dt = 0.001;
            for _ in 0..1000 {
                s = b.step(&s, &cmd, &V3::zeros(), dt);
            }
            let j = b.params().inertia_kg_m2[axis];
            // Omega = Gamma t / J, angle = Gamma t^2 / (2 J), about that axis only
            let omega_expected = 20.0 / j;
            assert!((s.omega_body_rad_s[axis] - omega_expected).abs() < 1e-9);
            let angle = 0.5 * 20.0 / j;
            let (ax, ang) = s.q_body_to_ned.axis_angle().unwrap();
            assert!((ang - angle).abs() < 1e-9, "axis {axis}: {ang} vs {angle}");
            assert!((ax[axis].abs() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn torque_free_spin_about_the_intermediate_axis_conserves_energy_and_momentum() {
        // GIVEN a spin about the intermediate principal axis with a small perturbation: the
        // Dzhanibekov tumble
        let p = VehicleParams {
            inertia_kg_m2: [11.3, 40.0, 68.5], // a clear intermediate axis
            thrust_time_constant_s: 0.0,
            torque_time_constant_s: 0.0,
            ..VehicleParams::default()
        };
        // No gravity: a free rigid body.
        let b = RigidBody::new(p, 0.0);
        let mut s = VehicleState::hovering(V3::zeros(), b.params(), 0.0);
        s.thrust_n = 0.0;
        s.omega_body_rad_s = V3::new(0.01, 2.0, 0.01);
        let e0 = b.kinetic_energy_j(&s);
        let h0 = b.angular_momentum_ned(&s);
        let mut min_omega_y = f64::INFINITY;
        for _ in 0..20_000 {
            s = b.step(&s, &ActuatorCommand::default(), &V3::zeros(), 0.001);
            min_omega_y = min_omega_y.min(s.omega_body_rad_s.y);
        }
        // THEN it tumbles (the intermediate axis is unstable) ...
        assert!(min_omega_y < 0.0, "no tumble: min omega_y {min_omega_y}");
        // ... and energy and angular momentum are conserved to 1e-8 relative over 20 s
        let e = b.kinetic_energy_j(&s);
        let h = b.angular_momentum_ned(&s);
        assert!(
            ((e - e0) / e0).abs() < 1e-8,
            "energy drift {}",
            (e - e0) / e0
        );
        assert!(
            (h - h0).norm() / h0.norm() < 1e-8,
            "momentum drift {}",
            (h - h0).norm() / h0.norm()
        );
        assert!((s.q_body_to_ned.quaternion().norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn actuator_lag_is_first_order() {
        let b = body(true);
        let mut s = VehicleState::hovering(V3::new(0.0, 0.0, -50.0), b.params(), 9.80665);
        let cmd = ActuatorCommand {
            thrust_n: s.thrust_n + 100.0,
            torque_body_nm: V3::new(10.0, 0.0, 0.0),
        };
        let t0 = s.thrust_n;
        for _ in 0..100 {
            s = b.step(&s, &cmd, &V3::zeros(), 0.001);
        }
        // after one time constant (0.1 s): 1 - 1/e of the step
        let frac = (s.thrust_n - t0) / 100.0;
        assert!((frac - (1.0 - (-1.0f64).exp())).abs() < 1e-6, "{frac}");
        assert!((s.torque_body_nm.x / 10.0 - (1.0 - (-2.0f64).exp())).abs() < 1e-6);
    }
}
