//! A flow-bias observer from the target's bearing (not in the paper).
//!
//! Eq (9) flies on the measured flow. A constant bias `beta` on it (Table I's EVA row has a mean
//! `b_y` error of 0.94 px, a bias of about 0.02 1/s in our flow; a gyro bias enters eq (28)'s
//! derotation the same way) moves the equilibrium of the closed loop to `v = d (k_I p + beta)`:
//! the line of sight turns towards `beta` at about `|beta| cos(theta)` rad/s and, from a start
//! near the edge of the field of view, the target leaves it before touchdown.
//!
//! The part of `beta` across the line of sight is observable from the bearing itself. With `r`
//! from the vehicle to the (fixed) target, `p = r / |r|` (NED) and `d = |r| p_z` the height over
//! the ground plane of the target, `p_dot = -(I - p p^T) v / |r|`; with `w = -v / d`:
//!
//! ```text
//! p_dot = p_z (I - p p^T) w = p_z (I - p p^T) (w_meas - beta)
//! ```
//!
//! The observer predicts the bearing with that kinematics and the current estimate `beta^`,
//! and corrects both with the measured bearing (a second-order observer, as gyro biases are
//! estimated in attitude filters):
//!
//! ```text
//! p^_dot    = p_z (I - p^ p^^T) (w_meas - beta^) + L1 e,    e = p - p^
//! beta^_dot = -(L2 / p_z) (I - p^ p^^T) e
//! ```
//!
//! For the error across the line of sight, `e_ddot + L1 e_dot + L2 e = 0` whatever `p_z`:
//! `L1 = 2 zeta omega_o`, `L2 = omega_o^2`. The part of `beta` along `p` changes only the speed
//! along the line of sight, which still vanishes as `d` does: it is neither observable nor
//! harmful, and stays unestimated. The controller flies eq (9) on `w_meas - beta^`.

use crate::Vec3;

/// Parameters of the observer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct FlowBiasObserverParams {
    /// `omega_o`, rad/s: the natural frequency of the error dynamics; 0 disables the observer.
    /// Ours: 0.5 (the bias settles in about 10 s of a 20 s descent; the nominal 10 000-run
    /// campaign of the simulator lands every run, against 97.7 % without the observer).
    pub omega_rad_s: f32,
    /// `zeta`, the damping ratio. Ours: 1 (no overshoot).
    pub damping: f32,
    /// Largest `|beta^|`, 1/s. Ours: 0.1 (five times the EVA bias in our flow).
    pub max_bias_1_s: f32,
    /// Floor of `p_z` in the gain `1 / p_z`, dimensionless. Ours: 0.3 (the target 73 deg from the
    /// vertical, beyond our camera's field of view).
    pub min_cos_line_of_sight: f32,
    /// A bearing innovation above this, rad, restarts the bearing estimate on the measurement
    /// (after a long loss of the target), keeping `beta^`. Ours: 0.2.
    pub max_innovation_rad: f32,
    /// Longest time, s, a correction is spread over; longer gaps between sightings count as
    /// this. Ours: 0.2 (five camera frames at 25 Hz).
    pub max_correction_dt_s: f32,
}

/// cbindgen:ignore
impl FlowBiasObserverParams {
    /// Off: `beta^` stays zero (the paper's controller).
    pub const DISABLED: Self = Self {
        omega_rad_s: 0.0,
        ..Self::OURS
    };

    /// Our values (see each field).
    pub const OURS: Self = Self {
        omega_rad_s: 0.5,
        damping: 1.0,
        max_bias_1_s: 0.1,
        min_cos_line_of_sight: 0.3,
        max_innovation_rad: 0.2,
        max_correction_dt_s: 0.2,
    };

    /// Whether every value is usable (finite, in range).
    pub fn is_valid(&self) -> bool {
        let pos = |x: f32| x > 0.0 && x.is_finite();
        self.omega_rad_s >= 0.0
            && self.omega_rad_s.is_finite()
            && pos(self.damping)
            && pos(self.max_bias_1_s)
            && pos(self.min_cos_line_of_sight)
            && self.min_cos_line_of_sight <= 1.0
            && pos(self.max_innovation_rad)
            && pos(self.max_correction_dt_s)
    }
}

impl Default for FlowBiasObserverParams {
    /// [`FlowBiasObserverParams::OURS`].
    fn default() -> Self {
        Self::OURS
    }
}

/// The observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowBiasObserver {
    params: FlowBiasObserverParams,
    /// `omega_o > 0` and every parameter valid (decided once, at construction).
    active: bool,
    p_hat_ned: Option<Vec3>,
    bias_ned_1_s: Vec3,
    since_sighting_s: f32,
}

impl FlowBiasObserver {
    /// At rest: no bearing estimate, `beta^ = 0`.
    pub fn new(params: FlowBiasObserverParams) -> Self {
        Self {
            params,
            active: params.omega_rad_s > 0.0 && params.is_valid(),
            p_hat_ned: None,
            bias_ned_1_s: Vec3::zeros(),
            since_sighting_s: 0.0,
        }
    }

    /// Back to [`new`](Self::new).
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }

    /// `beta^`, NED, 1/s.
    pub fn bias_ned_1_s(&self) -> Vec3 {
        self.bias_ned_1_s
    }

    /// One step of `dt_s`: predict with the flow the law uses (`None` when it has none), correct
    /// with a fresh target bearing (unit, NED; `None` when none arrived this step). Returns
    /// `beta^`. Non-finite inputs are ignored; the estimate stays finite and within
    /// `max_bias_1_s`.
    pub fn update(
        &mut self,
        w_meas_ned_1_s: Option<&Vec3>,
        target_dir_ned: Option<&Vec3>,
        dt_s: f32,
    ) -> Vec3 {
        let p = self.params;
        if !self.active {
            return Vec3::zeros();
        }
        let dt = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s
        } else {
            0.0
        };
        self.since_sighting_s = (self.since_sighting_s + dt).min(p.max_correction_dt_s);
        let finite = |v: &Vec3| v.iter().all(|x| x.is_finite());
        let sighting = target_dir_ned
            .filter(|d| finite(d) && (d.norm_squared() - 1.0).abs() < 2e-3)
            .copied();
        let Some(mut p_hat) = self.p_hat_ned else {
            self.p_hat_ned = sighting;
            self.since_sighting_s = 0.0;
            return self.bias_ned_1_s;
        };
        let p_z = |d: &Vec3| d.z.max(p.min_cos_line_of_sight);
        let across = |d: &Vec3, x: &Vec3| x - d * d.dot(x);
        // Predict.
        if let Some(w) = w_meas_ned_1_s.filter(|w| finite(w)) {
            let p_dot = across(&p_hat, &(w - self.bias_ned_1_s)) * p_z(&p_hat);
            p_hat += p_dot * dt;
        }
        // Correct.
        if let Some(meas) = sighting {
            let e = meas - p_hat;
            if e.norm_squared() > p.max_innovation_rad * p.max_innovation_rad {
                p_hat = meas;
            } else {
                let dt_c = self.since_sighting_s;
                let (l1, l2) = (
                    2.0 * p.damping * p.omega_rad_s,
                    p.omega_rad_s * p.omega_rad_s,
                );
                p_hat += e * (l1 * dt_c).min(1.0);
                let step = across(&p_hat, &e) * (-l2 * dt_c / p_z(&p_hat));
                let bias = self.bias_ned_1_s + step;
                let n2 = bias.norm_squared();
                self.bias_ned_1_s = if n2 > p.max_bias_1_s * p.max_bias_1_s {
                    bias * (p.max_bias_1_s / libm::sqrtf(n2))
                } else {
                    bias
                };
            }
            self.since_sighting_s = 0.0;
        }
        let n = p_hat.norm();
        self.p_hat_ned = (n > 1e-6 && n.is_finite()).then(|| p_hat * (1.0 / n));
        if !finite(&self.bias_ned_1_s) {
            self.bias_ned_1_s = Vec3::zeros();
        }
        self.bias_ned_1_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vehicle flying the closed loop of eq (9) on a biased flow, point-mass kinematics at the
    /// law's equilibrium `v = d (k_I p - (w_meas - w))`: the observer recovers the bias across
    /// the line of sight.
    #[test]
    fn recovers_a_constant_bias_across_the_line_of_sight() {
        let beta = Vec3::new(0.0, 0.02, 0.0);
        let target = Vec3::zeros();
        let mut pos = Vec3::new(6.0, 2.0, -20.0);
        let mut obs = FlowBiasObserver::new(FlowBiasObserverParams::OURS);
        let (dt, k_i) = (0.01f32, 0.25f32);
        for step in 0..1400u32 {
            let r = target - pos;
            let dir = r / r.norm();
            let d = -pos.z;
            // The law flies on w_meas - beta^: its equilibrium velocity.
            let v = (dir * k_i + beta - obs.bias_ned_1_s()) * d;
            let w_meas = -v / d + beta;
            // Sightings at 25 Hz, the flow at 100 Hz.
            let sighting = step.is_multiple_of(4).then_some(dir);
            obs.update(Some(&w_meas), sighting.as_ref(), dt);
            pos += v * dt;
        }
        let r = target - pos;
        let dir = r / r.norm();
        let across = |x: &Vec3| x - dir * dir.dot(x);
        let err = across(&(obs.bias_ned_1_s() - beta)).norm();
        assert!(err < 0.002, "bias error across the line of sight {err}");
    }

    #[test]
    fn disabled_stays_zero_and_bad_input_is_ignored() {
        let mut off = FlowBiasObserver::new(FlowBiasObserverParams::DISABLED);
        let w = Vec3::new(0.1, 0.2, 0.3);
        assert_eq!(off.update(Some(&w), Some(&Vec3::z()), 0.01), Vec3::zeros());
        let mut obs = FlowBiasObserver::new(FlowBiasObserverParams::OURS);
        let nan = Vec3::new(f32::NAN, 0.0, 1.0);
        for _ in 0..100 {
            let b = obs.update(Some(&nan), Some(&nan), f32::INFINITY);
            assert!(b.iter().all(|x| x.is_finite()));
        }
        obs.update(None, Some(&Vec3::z()), 0.01);
        for k in 0..1000 {
            let far = Vec3::new(1.0, 0.0, 0.0);
            let dir = if k % 2 == 0 { Vec3::z() } else { far };
            let b = obs.update(Some(&Vec3::new(5.0, -5.0, 1.0)), Some(&dir), 0.01);
            assert!(b.norm() <= FlowBiasObserverParams::OURS.max_bias_1_s * 1.0001);
        }
    }
}
