//! A flow sample to the translational flow `w*` (NED, 1/s): eq (28) for an affine sample,
//! with the IMU of its own frames when it carries one, else with this step's.

use super::imu_stage::ImuNow;
use super::measurements::FlowSample;
use super::params::Validity;
use crate::affine_flow::{flow_from_affine, AffineFlowParams};
use crate::{all_finite, Vec3};

/// The flow of `sample`, and whether a present sample was refused.
///
/// Refused: a quality below `validity.min_flow_quality`; an affine sample whose frame rates are
/// not finite or exceed `validity.max_rate_rad_s`, that carries no frame IMU while this step has
/// no attitude or rates, or that eq (28) refuses.
pub(crate) fn flow_of_sample(
    sample: &FlowSample,
    imu: &ImuNow,
    validity: &Validity,
    affine: &AffineFlowParams,
) -> (Option<Vec3>, bool) {
    let rates_ok = |w: &Vec3| all_finite(w) && w.amax() <= validity.max_rate_rad_s;
    match *sample {
        FlowSample::Missing => (None, false),
        FlowSample::Ned { w_ned_1_s, quality } => {
            let ok = quality >= validity.min_flow_quality;
            (ok.then_some(w_ned_1_s), !ok)
        }
        FlowSample::Affine {
            quality,
            displacement,
            frame_dt_s,
            frame_imu,
        } if quality >= validity.min_flow_quality => {
            let derotation = match (frame_imu, imu.attitude, imu.rates) {
                (Some(f), _, _) => {
                    rates_ok(&f.omega_body_rad_s).then_some((f.omega_body_rad_s, f.attitude))
                }
                (None, Some(att), Some(_)) => Some((imu.omega_or_zero(), att)),
                (None, _, _) => None,
            };
            let w = derotation.and_then(|(omega, att)| {
                flow_from_affine(&displacement, frame_dt_s, &omega, &att, affine).ok()
            });
            (w, w.is_none())
        }
        FlowSample::Affine { .. } => (None, true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::affine_flow::AffineDisplacement;
    use crate::controller::FrameImu;
    use crate::Attitude;

    fn imu(rates: Option<Vec3>) -> ImuNow {
        ImuNow {
            attitude: Some(Attitude::level()),
            r_body_to_ned: Some(crate::Mat3::identity()),
            rates,
        }
    }

    fn affine(frame_imu: Option<FrameImu>, quality: u8) -> FlowSample {
        FlowSample::Affine {
            displacement: AffineDisplacement::identity(),
            frame_dt_s: 0.04,
            quality,
            frame_imu,
        }
    }

    #[test]
    fn each_refusal_is_counted_and_a_missing_sample_is_not() {
        let (v, a) = (Validity::OURS, AffineFlowParams::default());
        let still = Some(Vec3::zeros());
        assert_eq!(
            flow_of_sample(&FlowSample::Missing, &imu(still), &v, &a),
            (None, false)
        );
        let q0 = FlowSample::Ned {
            w_ned_1_s: Vec3::zeros(),
            quality: 0,
        };
        assert_eq!(flow_of_sample(&q0, &imu(still), &v, &a), (None, true));
        assert_eq!(
            flow_of_sample(&affine(None, 0), &imu(still), &v, &a),
            (None, true)
        );
        // No rates and no frame IMU: it cannot be derotated.
        assert_eq!(
            flow_of_sample(&affine(None, 9), &imu(None), &v, &a),
            (None, true)
        );
        let wild = FrameImu {
            omega_body_rad_s: Vec3::new(1e6, 0.0, 0.0),
            attitude: Attitude::level(),
        };
        assert_eq!(
            flow_of_sample(&affine(Some(wild), 9), &imu(still), &v, &a),
            (None, true)
        );
        // A still camera: zero flow, with either IMU.
        let frame = FrameImu {
            omega_body_rad_s: Vec3::zeros(),
            attitude: Attitude::level(),
        };
        for s in [affine(Some(frame), 9), affine(None, 9)] {
            assert_eq!(
                flow_of_sample(&s, &imu(still), &v, &a),
                (Some(Vec3::zeros()), false)
            );
        }
    }
}
