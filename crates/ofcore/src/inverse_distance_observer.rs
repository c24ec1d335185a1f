//! `kappa = 1/d`, the inverse distance to the ground, from the flow and the controller's own
//! acceleration (ours, not in the paper): what the delay prediction needs to carry a
//! late flow through the commands that followed it.
//!
//! Between two flow samples exposed at `t1 < t2` (the delay prediction's model):
//!
//! ```text
//! w2 - w1 + int_{t1}^{t2} w_z w dt = -int_{t1}^{t2} kappa a dt ~= kappa(t2) X,   X = -int a dt
//! ```
//!
//! a scalar regression `Y = kappa X` on each pair of samples, `Y` from the flow, `X` from the
//! remembered commands. `kappa` changes between pairs by `kappa_dot = -w_z kappa`, which the
//! flow measures: the estimate is the least-squares `kappa_now` over every past pair, each pair
//! carried to the present by `kappa(t) = kappa_now exp(int_t^now w_z)`, old pairs forgotten
//! with the time constant `memory_s`. Recursively, with `S = sum c^2 |X|^2`, `Z = sum c X.Y`:
//!
//! ```text
//! per step dt:  S <- S e^2 f,  Z <- Z e f,   e = exp(w_z dt), f = exp(-dt / memory_s)
//! per pair:     S += c^2 |X|^2, Z += c X.Y,   c = exp(int_{t2}^{now} w_z)
//! kappa^ = Z / (S + prior_weight),  clamped to [0, max_1_m]
//! ```
//!
//! `prior_weight` pulls an estimate with little behind it towards 0 (no prediction), the
//! conservative side. Where the vehicle does not accelerate, `kappa` is unobservable, and
//! unneeded: the prediction's `kappa a` term vanishes with `a`.

/// Parameters of the observer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct InverseDistanceParams {
    /// Time constant of the forgetting, s. Ours: 3 (75 pairs at 25 Hz; shorter follows the
    /// noise of the flow differences).
    pub memory_s: f32,
    /// Weight of the prior `kappa = 0`, (m/s)^2 of `|X|^2`. Ours: 0.002 (about a second of
    /// pairs at 1 m/s^2 of acceleration).
    pub prior_weight_m2_s2: f32,
    /// Largest estimate, 1/m. Ours: 10 (a distance of 0.1 m).
    pub max_1_m: f32,
}

/// cbindgen:ignore
impl InverseDistanceParams {
    /// Ours (the field docs).
    pub const OURS: Self = Self {
        memory_s: 3.0,
        prior_weight_m2_s2: 0.002,
        max_1_m: 10.0,
    };

    /// Every number positive and finite.
    pub fn is_valid(&self) -> bool {
        let pos = |x: f32| x > 0.0 && x.is_finite();
        pos(self.memory_s) && pos(self.prior_weight_m2_s2) && pos(self.max_1_m)
    }
}

impl Default for InverseDistanceParams {
    fn default() -> Self {
        Self::OURS
    }
}

/// The observer's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseDistanceObserver {
    params: InverseDistanceParams,
    s: f32,
    z: f32,
}

impl InverseDistanceObserver {
    /// No pair seen.
    pub const fn new(params: InverseDistanceParams) -> Self {
        Self {
            params,
            s: 0.0,
            z: 0.0,
        }
    }

    /// Forget every pair.
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }

    /// `kappa^`, 1/m.
    pub fn kappa_1_m(&self) -> f32 {
        let k = self.z / (self.s + self.params.prior_weight_m2_s2);
        if k.is_finite() {
            // (not `clamp`: it panics on a bound it cannot see is ordered)
            k.max(0.0).min(self.params.max_1_m)
        } else {
            0.0
        }
    }

    /// Advance by a step of `dt_s` flown at the vertical flow `w_z_1_s`.
    pub fn propagate(&mut self, w_z_1_s: f32, dt_s: f32) {
        let e = libm::expf((w_z_1_s * dt_s).clamp(-1.0, 1.0));
        let f = libm::expf(-dt_s / self.params.memory_s);
        self.s *= e * e * f;
        self.z *= e * f;
        self.keep_finite();
    }

    /// One pair: `y = w2 - w1 + int w_z w dt` and `x = -int a dt` over the pair's interval,
    /// `c = exp(int w_z dt)` from the later sample's exposure to the present.
    pub fn observe(&mut self, y: &crate::Vec3, x: &crate::Vec3, c: f32) {
        if !(crate::all_finite(y) && crate::all_finite(x) && c.is_finite() && c > 0.0) {
            return;
        }
        self.s += c * c * x.norm_squared();
        self.z += c * x.dot(y);
        self.keep_finite();
    }

    fn keep_finite(&mut self) {
        if !(self.s.is_finite() && self.z.is_finite()) {
            self.reset();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    #[test]
    fn pairs_give_the_inverse_distance_and_it_follows_the_descent() {
        // GIVEN pairs exact for kappa = 2 1/m, at the present (c = 1)
        let mut o = InverseDistanceObserver::new(InverseDistanceParams {
            prior_weight_m2_s2: 1e-6,
            ..InverseDistanceParams::OURS
        });
        assert_eq!(o.kappa_1_m(), 0.0);
        for k in 0..200 {
            let x = Vec3::new(0.04, -0.02, 0.01) * (k as f32 * 0.3).sin();
            o.observe(&(x * 2.0), &x, 1.0);
            o.propagate(0.0, 0.04);
        }
        assert!((o.kappa_1_m() - 2.0).abs() < 0.01, "{}", o.kappa_1_m());
        // WHEN the vehicle descends at w_z = -0.5 1/s for 1 s with no pair THEN kappa grows by e^0.5
        for _ in 0..100 {
            o.propagate(-0.5, 0.01);
        }
        let want = 2.0 * libm::expf(0.5);
        assert!((o.kappa_1_m() - want).abs() < 0.02, "{}", o.kappa_1_m());
        // AND garbage is ignored
        o.observe(&Vec3::new(f32::NAN, 0.0, 0.0), &Vec3::x(), 1.0);
        o.observe(&Vec3::x(), &Vec3::x(), f32::INFINITY);
        assert!((o.kappa_1_m() - want).abs() < 0.02);
        // The prior pulls an estimate with little behind it towards 0
        let mut o = InverseDistanceObserver::new(InverseDistanceParams::OURS);
        let x = Vec3::new(0.01, 0.0, 0.0);
        o.observe(&(x * 2.0), &x, 1.0);
        assert!(o.kappa_1_m() < 0.2, "{}", o.kappa_1_m());
    }
}
