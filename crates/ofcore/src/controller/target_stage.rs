//! The target stage: the bearing `p` to its NED direction `R p`, held, and the latch of
//! `k_I = k_I' / <p, eta>` at the first sighting (Sec. IV).

use super::delay_stage::DelayStage;
use super::hold::Held;
use super::params::IntegralGain;
use super::status::Status;
use crate::gain_design::integral_gain_from_line_of_sight;
use crate::{all_finite, e_z, Mat3, Vec3};

/// The target this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TargetNow {
    /// A valid bearing arrived this step: `R p`, unit, NED.
    pub fresh_dir_ned: Option<Vec3>,
    /// The direction in force (fresh or held).
    pub dir_ned: Option<Vec3>,
}

/// The held direction and the latched `k_I`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TargetStage {
    dir_ned: Held<Vec3>,
    k_i_1_s: Option<f32>,
}

impl TargetStage {
    /// Before any sighting: a fixed `k_I` is in force at once, a line-of-sight one once latched.
    pub fn new(k_i: &IntegralGain) -> Self {
        Self {
            dir_ned: Held::empty(),
            k_i_1_s: match *k_i {
                IntegralGain::Fixed { k_i_1_s } => Some(k_i_1_s),
                IntegralGain::FromLineOfSight { .. } => None,
            },
        }
    }

    /// Time since the last valid bearing (since the start before any), s.
    pub fn age_s(&self) -> f32 {
        self.dir_ned.age_s()
    }

    /// `k_I` in force, 1/s (0 before the latch).
    pub fn k_i_1_s(&self) -> f32 {
        self.k_i_1_s.unwrap_or(0.0)
    }

    /// Take this step's bearing (body frame, any length), `age_s` old (the delay stage
    /// rotates it by the attitude of its exposure and predicts it to the present). A bearing
    /// that is not finite or shorter than 1e-6, one without an attitude to rotate it, or one
    /// whose age the delay stage refuses, is refused (counted).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        bearing_body: Option<Vec3>,
        age_s: f32,
        r_body_to_ned: Option<&Mat3>,
        k_i: &IntegralGain,
        dt_s: f32,
        hold_s: f32,
        delay: &mut DelayStage,
        status: &mut Status,
    ) -> TargetNow {
        let fresh = match (bearing_body, r_body_to_ned) {
            (Some(b), Some(r)) => {
                let n = b.norm();
                let ok = all_finite(&b) && n > 1e-6 && n.is_finite();
                status.reject(!ok);
                ok.then(|| delay.target_dir_now(&(b / n), age_s, r, status))
                    .flatten()
            }
            (Some(_), None) => {
                status.reject(true);
                None
            }
            _ => None,
        };
        if let (
            Some(dir),
            None,
            IntegralGain::FromLineOfSight {
                k_i_prime_1_s,
                min_cos_line_of_sight,
            },
        ) = (fresh, self.k_i_1_s, *k_i)
        {
            let cos = dir.dot(&e_z()).max(min_cos_line_of_sight).min(1.0);
            self.k_i_1_s = integral_gain_from_line_of_sight(k_i_prime_1_s, cos).ok();
        }
        let (dir_ned, s) = self.dir_ned.step(fresh, dt_s, hold_s);
        status.target = s;
        TargetNow {
            fresh_dir_ned: fresh,
            dir_ned,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k_i_latches_at_the_first_sighting_and_stays() {
        let k_i = IntegralGain::PAPER;
        let mut t = TargetStage::new(&k_i);
        let r = Mat3::identity();
        let mut st = Status::default();
        let mut d = DelayStage::new(crate::controller::params::DelayCompensation::OURS);
        assert_eq!(t.k_i_1_s(), 0.0);
        t.update(
            Some(Vec3::new(0.0, 0.0, 0.0)),
            0.0,
            Some(&r),
            &k_i,
            0.01,
            1.0,
            &mut d,
            &mut st,
        );
        assert_eq!((t.k_i_1_s(), st.rejected), (0.0, 1));
        t.update(
            Some(Vec3::new(1.0, 0.0, 1.0)),
            0.0,
            Some(&r),
            &k_i,
            0.01,
            1.0,
            &mut d,
            &mut st,
        );
        let latched = 0.25 * core::f32::consts::SQRT_2;
        assert!((t.k_i_1_s() - latched).abs() < 1e-6);
        t.update(
            Some(Vec3::z()),
            0.0,
            Some(&r),
            &k_i,
            0.01,
            1.0,
            &mut d,
            &mut st,
        );
        assert!((t.k_i_1_s() - latched).abs() < 1e-6);
        // A bearing without an attitude cannot be rotated to NED: refused.
        let mut st = Status::default();
        let now = t.update(Some(Vec3::z()), 0.0, None, &k_i, 0.01, 1.0, &mut d, &mut st);
        assert_eq!((now.fresh_dir_ned, st.rejected), (None, 1));
        assert!(now.dir_ned.is_some());
    }
}
