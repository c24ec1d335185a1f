//! The first stage of the controller: the IMU's attitude and body rates, validated and held.

use super::hold::Held;
use super::params::{HoldTimes, Validity};
use super::status::Status;
use crate::{all_finite, Attitude, Mat3, Vec3};

/// The attitude and rates in force this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ImuNow {
    /// The attitude (fresh or held).
    pub attitude: Option<Attitude>,
    /// `R`, body to NED, of that attitude.
    pub r_body_to_ned: Option<Mat3>,
    /// The body rates (fresh or held), rad/s.
    pub rates: Option<Vec3>,
}

impl ImuNow {
    /// The rates in force, zero when none (eq (23) then damps nothing).
    pub fn omega_or_zero(&self) -> Vec3 {
        self.rates.unwrap_or_else(Vec3::zeros)
    }
}

/// The held attitude and rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ImuStage {
    attitude: Held<Attitude>,
    rates: Held<Vec3>,
}

impl ImuStage {
    pub const fn new() -> Self {
        Self {
            attitude: Held::empty(),
            rates: Held::empty(),
        }
    }

    /// Take this step's IMU. A rate vector with a non-finite component or one above
    /// `validity.max_rate_rad_s` is refused (counted in `status`); an attitude is valid by
    /// construction ([`Attitude`] is a checked unit quaternion).
    pub fn update(
        &mut self,
        attitude: Option<Attitude>,
        omega_body_rad_s: Option<Vec3>,
        dt_s: f32,
        hold: &HoldTimes,
        validity: &Validity,
        status: &mut Status,
    ) -> ImuNow {
        let (attitude, s) = self.attitude.step(attitude, dt_s, hold.attitude_s);
        status.attitude = s;
        let rates_valid =
            omega_body_rad_s.filter(|w| all_finite(w) && w.amax() <= validity.max_rate_rad_s);
        status.reject(omega_body_rad_s.is_some() && rates_valid.is_none());
        let (rates, s) = self.rates.step(rates_valid, dt_s, hold.rates_s);
        status.rates = s;
        ImuNow {
            attitude,
            r_body_to_ned: attitude.map(|a| a.r_body_to_ned()),
            rates,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::SignalStatus;

    #[test]
    fn wild_rates_are_refused_and_the_last_good_ones_held() {
        let mut s = ImuStage::new();
        let (hold, validity) = (HoldTimes::OURS, Validity::OURS);
        let mut st = Status::default();
        let good = Vec3::new(0.1, 0.0, 0.0);
        s.update(
            Some(Attitude::level()),
            Some(good),
            0.01,
            &hold,
            &validity,
            &mut st,
        );
        for bad in [f32::NAN, f32::INFINITY, 36.0] {
            let mut st = Status::default();
            let now = s.update(
                None,
                Some(Vec3::new(bad, 0.0, 0.0)),
                0.01,
                &hold,
                &validity,
                &mut st,
            );
            assert_eq!(st.rejected, 1);
            assert_eq!((st.rates, now.rates), (SignalStatus::Held, Some(good)));
            assert_eq!(st.attitude, SignalStatus::Held);
        }
        // Past the hold time: none, and zero rates in eq (23).
        let mut st = Status::default();
        let now = s.update(None, None, 0.2, &hold, &validity, &mut st);
        assert_eq!((now.attitude, now.rates), (None, None));
        assert_eq!(now.omega_or_zero(), Vec3::zeros());
    }
}
