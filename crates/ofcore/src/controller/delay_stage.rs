//! The delay stage: late flow samples and target bearings predicted to the present
//! ([`crate::delay_prediction`]), their ages checked, `kappa = 1/d` estimated
//! ([`crate::inverse_distance_observer`]).
//!
//! A sample's age is the time from its frames' exposure to this step. With
//! `delay.max_age_s = 0` ages are ignored (every sample taken as of now: the paper's reading).
//! Otherwise a sample with an age that is not a finite number in `[0, max_age_s]`, older than
//! the remembered steps reach, or exposed before the last one taken (out of order), is refused.

use super::params::{ControllerParams, DelayCompensation};
use super::status::Status;
use crate::delay_prediction::{commanded_accel_ned, Step, StepHistory};
use crate::inverse_distance_observer::InverseDistanceObserver;
use crate::{Attitude, Mat3, Vec3};

/// Steps remembered: 0.64 s at the simulator's 100 Hz, 0.256 s at 250 Hz.
pub(crate) const HISTORY_STEPS: usize = 64;

/// A flow sample taken for the `kappa` regression.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Taken {
    w_ned_1_s: Vec3,
    /// Its age now, s.
    age_s: f32,
}

/// The stage's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DelayStage {
    params: DelayCompensation,
    history: StepHistory<HISTORY_STEPS>,
    kappa: InverseDistanceObserver,
    last_flow: Option<Taken>,
    /// The age the newest flow sample had when it was taken, s.
    taken_age_s: f32,
    /// Age now of the newest target bearing taken, s.
    last_target_age_s: Option<f32>,
}

/// What the previous step left: its thrust and the flow it flew on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PreviousStep {
    pub thrust_n: f32,
    pub w_ned_1_s: Vec3,
}

impl DelayStage {
    pub const fn new(params: DelayCompensation) -> Self {
        Self {
            params,
            history: StepHistory::new(),
            kappa: InverseDistanceObserver::new(params.inverse_distance),
            last_flow: None,
            taken_age_s: 0.0,
            last_target_age_s: None,
        }
    }

    fn enabled(&self) -> bool {
        self.params.max_age_s > 0.0
    }

    /// `kappa^`, 1/m.
    pub fn kappa_1_m(&self) -> f32 {
        self.kappa.kappa_1_m()
    }

    /// Remember the step that just ended (`dt_s` long, flown with `prev` at `attitude`).
    pub fn begin<const N: usize>(
        &mut self,
        prev: &PreviousStep,
        attitude: Option<&Attitude>,
        dt_s: f32,
        p: &ControllerParams<N>,
    ) {
        if !self.enabled() || dt_s <= 0.0 {
            return;
        }
        let Some(att) = attitude else {
            // Without an attitude the acceleration is unknown: the prediction starts over.
            self.history.clear();
            return;
        };
        let a = commanded_accel_ned(prev.thrust_n, p.mass_kg, p.gravity_m_s2, att);
        self.history.push(Step {
            dt_s,
            accel_ned_m_s2: a,
            w_ned_1_s: prev.w_ned_1_s,
            attitude: *att,
        });
        self.kappa.propagate(prev.w_ned_1_s.z, dt_s);
        if let Some(t) = &mut self.last_flow {
            t.age_s += dt_s;
        }
        if let Some(a) = &mut self.last_target_age_s {
            *a += dt_s;
        }
    }

    /// True when a sample of `age_s` may be taken after one whose age is now `last_s`.
    fn age_ok(&self, age_s: f32, last_s: Option<f32>) -> bool {
        let in_range = age_s >= 0.0 && age_s <= self.params.max_age_s;
        in_range && last_s.is_none_or(|l| age_s <= l) && self.history.covers(age_s)
    }

    /// A valid flow sample of `age_s` carried to the present; `None` (counted) when its age is
    /// refused.
    pub fn flow_now(&self, w: Vec3, age_s: f32, status: &mut Status) -> Option<Vec3> {
        if !self.enabled() || age_s == 0.0 {
            return Some(w);
        }
        let ok = self.age_ok(age_s, self.last_flow.map(|t| t.age_s));
        status.late_refused |= !ok;
        status.reject(!ok);
        let w_now = ok
            .then(|| self.history.predict_flow(&w, age_s, self.kappa_1_m()))
            .flatten();
        status.reject(ok && w_now.is_none());
        w_now
    }

    /// A flow sample the controller took: the pair it forms with the previous one goes to the
    /// `kappa` regression.
    pub fn took_flow(&mut self, w: Vec3, age_s: f32) {
        if !self.enabled() {
            return;
        }
        if let Some(prev) = self.last_flow {
            self.regress(&prev, &w, age_s);
        }
        self.last_flow = Some(Taken {
            w_ned_1_s: w,
            age_s,
        });
        self.taken_age_s = age_s;
    }

    /// The scale on `k_P` that keeps the flow loop's gain times the flow's age,
    /// `k_P kappa^ tau`, at most `max_gain_age` (1 when it is already, or ages are ignored).
    pub fn k_p_scale(&self, k_p_m_s: f32) -> f32 {
        let g = k_p_m_s * self.kappa_1_m() * self.taken_age_s;
        let max = self.params.max_gain_age;
        if self.enabled() && g > max && g.is_finite() {
            max / g
        } else {
            1.0
        }
    }

    fn regress(&mut self, prev: &Taken, w: &Vec3, age_s: f32) {
        let (Some((a_prev, wz_prev)), Some((a_now, wz_now))) = (
            self.history.integrals(prev.age_s),
            self.history.integrals(age_s),
        ) else {
            return;
        };
        let interval_s = prev.age_s - age_s;
        if interval_s <= 0.0 {
            return;
        }
        let mean_w = (prev.w_ned_1_s + w) * 0.5;
        let y = w - prev.w_ned_1_s + mean_w * (wz_prev - wz_now);
        let x = -(a_prev - a_now);
        self.kappa
            .observe(&y, &x, libm::expf(wz_now.clamp(-20.0, 20.0)));
    }

    /// The NED direction of a bearing of `age_s` seen through `r_now` (this step's attitude):
    /// rotated by the attitude at its exposure and carried to the present. `None` (counted)
    /// when its age is refused.
    pub fn target_dir_now(
        &mut self,
        bearing_unit_body: &Vec3,
        age_s: f32,
        r_now: &Mat3,
        status: &mut Status,
    ) -> Option<Vec3> {
        if !self.enabled() || age_s == 0.0 {
            if self.enabled() {
                self.last_target_age_s = Some(0.0);
            }
            return Some(r_now * bearing_unit_body);
        }
        let ok = self.age_ok(age_s, self.last_target_age_s);
        status.late_refused |= !ok;
        status.reject(!ok);
        let dir = ok
            .then(|| self.predict_dir(bearing_unit_body, age_s))
            .flatten();
        status.reject(ok && dir.is_none());
        if dir.is_some() {
            self.last_target_age_s = Some(age_s);
        }
        dir
    }

    fn predict_dir(&self, bearing_unit_body: &Vec3, age_s: f32) -> Option<Vec3> {
        let att = self.history.attitude_at(age_s)?;
        self.history
            .predict_bearing(&att.body_to_ned(bearing_unit_body), age_s)
    }

    /// Back to the start.
    pub fn reset(&mut self) {
        *self = Self::new(self.params);
    }
}
