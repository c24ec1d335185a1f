//! Late measurements predicted to the present (ours, not in the paper): the flow and the
//! target bearing of frames exposed `age_s` ago, carried forward over the controller's own
//! recent steps.
//!
//! # The model
//!
//! With the ground the plane whose distance `d` scales the flow (eq (5): `w = -v/d`, NED), the
//! vehicle's acceleration `a = v_dot` and `kappa = 1/d`:
//!
//! ```text
//! w_dot     = -kappa a - w_z w          (d_dot = -v_z, so d_dot/d = w_z)
//! kappa_dot = -w_z kappa
//! ```
//!
//! and the unit NED direction `p` to a target on that ground (at range `rho = d / p_z`):
//!
//! ```text
//! p_dot = (-v + (v.p) p) / rho = p_z (w - (w.p) p)
//! ```
//!
//! The acceleration is the controller's own: over each step, the thrust it commanded at the
//! step's start along the body's `-e_z` turned by the IMU's attitude, plus gravity,
//! `a = g e_z - (T/m) R e_z` (drag, wind and a thrust the rotor does not deliver are the
//! model's error). `kappa` comes from [`crate::inverse_distance_observer`]. A sample exposed
//! `age_s` before the present is integrated by Euler steps over the remembered steps that
//! cover its age (the oldest in part): this is the state-prediction form of a Smith predictor,
//! with the process model above in place of a fixed plant.
//!
//! # The gain bound near the ground
//!
//! Eq (9) closes `v_dot = u/m + g e_z = k_P (w + k_I R p)` with `w = -v/d`: the flow loop
//! alone is `v_dot = -(k_P/d) v`, a first-order loop of gain `K = k_P/d` (eq (21)'s pole
//! placement fixes `k_P` for one design height; the pole moves with `1/d` as the vehicle
//! descends: 12.5 rad/s at 0.2 m for the paper's `k_P = 2.5`). Delayed by `tau`,
//! `v_dot = -K v(t - tau)` is stable only for `K tau < pi/2`, and its damping is poor well
//! before that; with the low-pass filter of Sec. V and the attitude loop in series the margin
//! is smaller still. The prediction removes the delay as far as its model holds; what it misses
//! (an error in `kappa`, unmodelled forces) acts through the full delay. So near the ground
//! the controller flies eq (9) with `k_P' = s k_P`, `s = min(1, c / (k_P kappa^ tau))`, which
//! keeps `k_P' kappa^ tau <= c` (`delay.max_gain_age`, ours 0.5). The whole law less gravity
//! scales with `s`, so the equilibrium `v = k_I d R p` of eq (9) and the target it converges to
//! are the paper's; only the loop's bandwidth is bounded (the final metres take longer). At
//! zero age `s = 1`: the paper's landings are unchanged, bit for bit.
//!
//! What it assumes: a flat ground (the flow's `d` and the target's ground are the same plane);
//! the thrust is delivered as commanded; the measurement's age is known (the frame's exposure
//! time against the IMU clock). Memory is bounded: [`StepHistory`] holds the last `H` steps,
//! and a sample older than they reach is not predicted ([`StepHistory::covers`]).

use crate::{e_z, Attitude, Vec3};

/// One controller step as the predictor remembers it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The step's length, s.
    pub dt_s: f32,
    /// The acceleration over the step, NED, m/s^2: `g e_z - (T/m) R e_z`.
    pub accel_ned_m_s2: Vec3,
    /// The flow in force over the step, NED, 1/s.
    pub w_ned_1_s: Vec3,
    /// The attitude at the step's end, body to NED.
    pub attitude: Attitude,
}

/// A ring of the last `H` steps, newest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepHistory<const H: usize> {
    steps: [Option<Step>; H],
    /// Where the next step goes.
    head: usize,
}

impl<const H: usize> Default for StepHistory<H> {
    fn default() -> Self {
        Self::new()
    }
}

/// The part of a step a span takes: the step and the time of it inside the span, s.
type Slice = (Step, f32);

impl<const H: usize> StepHistory<H> {
    /// Empty.
    pub const fn new() -> Self {
        Self {
            steps: [None; H],
            head: 0,
        }
    }

    /// Forget every step.
    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// Remember a step that just ended.
    pub fn push(&mut self, step: Step) {
        if let Some(slot) = self.steps.get_mut(self.head) {
            *slot = Some(step);
        }
        self.head = if self.head + 1 >= H { 0 } else { self.head + 1 };
    }

    /// The `k`-th newest step (0: the newest).
    fn back(&self, k: usize) -> Option<Step> {
        if k >= H {
            return None;
        }
        let i = (self.head + H - 1 - k) % H.max(1);
        self.steps.get(i).copied().flatten()
    }

    /// True when the remembered steps reach back `age_s` (a non-negative finite age).
    pub fn covers(&self, age_s: f32) -> bool {
        age_s.is_finite() && age_s >= 0.0 && self.oldest_of(age_s).is_some()
    }

    /// How many steps back a span of `age_s` starts and the time it takes of that oldest step.
    fn oldest_of(&self, age_s: f32) -> Option<(usize, f32)> {
        let mut left_s = age_s;
        for k in 0..H {
            if left_s <= 0.0 {
                return Some((k, 0.0));
            }
            let dt = self.back(k)?.dt_s;
            // (a microsecond of rounding: ten 0.01 s steps cover 0.1 s)
            if dt >= left_s - 1e-6 {
                return Some((k + 1, left_s.min(dt)));
            }
            left_s -= dt;
        }
        (left_s <= 0.0).then_some((H, 0.0))
    }

    /// Visit the span of the last `age_s`, oldest first, each step with the time of it inside
    /// the span. False (nothing visited) when the history does not reach that far.
    fn visit(&self, age_s: f32, mut f: impl FnMut(Slice)) -> bool {
        if !(age_s.is_finite() && age_s >= 0.0) {
            return false;
        }
        let Some((n, first_s)) = self.oldest_of(age_s) else {
            return false;
        };
        for k in (0..n).rev() {
            if let Some(s) = self.back(k) {
                f((s, if k + 1 == n { first_s } else { s.dt_s }));
            }
        }
        true
    }

    /// `int a dt` and `int w_z dt` over the last `age_s`, m/s and 1.
    pub fn integrals(&self, age_s: f32) -> Option<(Vec3, f32)> {
        let (mut a, mut wz) = (Vec3::zeros(), 0.0);
        self.visit(age_s, |(s, dt)| {
            a += s.accel_ned_m_s2 * dt;
            wz += s.w_ned_1_s.z * dt;
        })
        .then_some((a, wz))
    }

    /// The attitude at the end of the step that ended closest to `age_s` ago (the present's
    /// when `age_s` is 0).
    pub fn attitude_at(&self, age_s: f32) -> Option<Attitude> {
        let (n, first_s) = self.oldest_of(age_s)?;
        if n == 0 {
            return self.back(0).map(|s| s.attitude);
        }
        // The span's oldest step ends `first_s` after the exposure; the one before it ends
        // `dt - first_s` before it.
        let oldest = self.back(n - 1)?;
        match self.back(n) {
            Some(before) if first_s > oldest.dt_s - first_s => Some(before.attitude),
            _ => Some(oldest.attitude),
        }
    }

    /// The flow `w_then` of frames exposed `age_s` ago carried to the present by `w_dot =
    /// -kappa a - w_z w`, with `kappa_now` the present `1/d`, 1/m (carried back by the
    /// remembered `w_z`). `None` when the history does not reach back `age_s`.
    pub fn predict_flow(&self, w_then: &Vec3, age_s: f32, kappa_now: f32) -> Option<Vec3> {
        let (_, wz_integral) = self.integrals(age_s)?;
        let mut kappa = kappa_now * libm::expf(wz_integral.clamp(-20.0, 20.0));
        let mut w = *w_then;
        self.visit(age_s, |(s, dt)| {
            w += (-s.accel_ned_m_s2 * kappa - w * w.z) * dt;
            kappa *= libm::expf((-s.w_ned_1_s.z * dt).clamp(-20.0, 20.0));
        });
        crate::all_finite(&w).then_some(w)
    }

    /// The unit NED direction `dir_then` to a target on the ground, seen `age_s` ago, carried
    /// to the present by `p_dot = p_z (w - (w.p) p)` with the remembered flow.
    pub fn predict_bearing(&self, dir_then: &Vec3, age_s: f32) -> Option<Vec3> {
        let mut p = *dir_then;
        if !self.visit(age_s, |(s, dt)| {
            let w = s.w_ned_1_s;
            p += (w - p * w.dot(&p)) * (p.z * dt);
        }) {
            return None;
        }
        let n = p.norm();
        (n > 1e-6 && n.is_finite()).then(|| p / n)
    }
}

/// The acceleration a step flies: `g e_z - (T/m) R e_z`, NED, m/s^2.
pub fn commanded_accel_ned(thrust_n: f32, mass_kg: f32, gravity_m_s2: f32, r: &Attitude) -> Vec3 {
    e_z() * gravity_m_s2 - r.body_to_ned(&e_z()) * (thrust_n / mass_kg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(dt_s: f32, a: Vec3, w: Vec3) -> Step {
        Step {
            dt_s,
            accel_ned_m_s2: a,
            w_ned_1_s: w,
            attitude: Attitude::level(),
        }
    }

    /// Fly `v_dot = a(t)` from height `d0` with exact kinematics, sampling the flow; the
    /// prediction of an old sample must equal the present's flow to the Euler error.
    #[test]
    fn a_late_flow_is_carried_to_the_present_flow() {
        let dt = 0.01_f32;
        let (mut v, mut d) = (Vec3::new(1.0, -0.5, 0.8), 2.0_f32);
        let mut h = StepHistory::<32>::new();
        let mut flows = [Vec3::zeros(); 21];
        for (k, slot) in flows.iter_mut().enumerate() {
            *slot = -v / d;
            let a = Vec3::new(0.5, 1.0, -2.0) * (1.0 + 0.5 * (k as f32 * 0.3).sin());
            h.push(step(dt, a, -v / d));
            v += a * dt;
            d -= v.z * dt;
        }
        let w_now = -v / d;
        let w_then = flows[11];
        let w = h.predict_flow(&w_then, 0.1, 1.0 / d).unwrap();
        assert!((w - w_now).norm() < 0.01, "{w:?} vs {w_now:?}");
        // Without the prediction the sample is 0.1 s old: far off
        assert!((w_then - w_now).norm() > 0.05);
        // Beyond the history: none
        assert!(h.predict_flow(&w_then, 0.25, 1.0).is_none());
        assert!(h.predict_flow(&w_then, f32::NAN, 1.0).is_none());
        assert!(h.covers(0.2) && !h.covers(0.215) && !h.covers(-1.0));
    }

    #[test]
    fn a_late_bearing_follows_the_vehicle_over_the_ground() {
        // GIVEN a target at the origin, the vehicle at (3, 0, -2) moving at v
        let v = Vec3::new(-1.0, 0.5, 0.4);
        let (dt, n) = (0.01_f32, 10);
        let mut x = Vec3::new(3.0, 0.0, -2.0);
        let dir = |x: Vec3| (-x).normalize();
        let then = dir(x);
        let mut h = StepHistory::<16>::new();
        for _ in 0..n {
            h.push(step(dt, Vec3::zeros(), -v / -x.z));
            x += v * dt;
        }
        let p = h.predict_bearing(&then, 0.1).unwrap();
        assert!((p - dir(x)).norm() < 2e-3, "{p:?} vs {:?}", dir(x));
        assert!((then - dir(x)).norm() > 0.01);
    }

    #[test]
    fn the_attitude_of_an_age_is_the_nearest_steps() {
        let mut h = StepHistory::<4>::new();
        for k in 0..6 {
            let mut s = step(0.01, Vec3::zeros(), Vec3::zeros());
            s.attitude = Attitude::from_euler_rad(0.1 * k as f32, 0.0, 0.0).unwrap();
            h.push(s);
        }
        let roll = |age: f32| h.attitude_at(age).unwrap().euler_rad().0;
        assert!((roll(0.0) - 0.5).abs() < 1e-5);
        assert!((roll(0.011) - 0.4).abs() < 1e-5);
        assert!((roll(0.019) - 0.3).abs() < 1e-5);
        assert!(h.attitude_at(0.05).is_none());
    }
}
