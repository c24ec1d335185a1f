//! The obstacle stage: the `gamma_i` integrators of eq (13)/(18) and their summed repulsion.

use super::status::Status;
use crate::obstacle_avoidance::{ObstacleAvoidance, ObstacleMeasurement, SlotStatus};
use crate::{Mat3, Vec3};

/// Integrate every slot (when the attitude is known; without it every slot is unmeasured) and
/// return the summed repulsion (NED, N). Counts held and lost slots, and refuses a present
/// measurement the slot did not take.
pub(crate) fn repulsion<const N: usize>(
    obstacles: &mut ObstacleAvoidance<N>,
    measurements: &[Option<ObstacleMeasurement>; N],
    r_body_to_ned: Option<&Mat3>,
    mass_kg: f32,
    dt_s: f32,
    status: &mut Status,
) -> Vec3 {
    let force = match r_body_to_ned {
        Some(r) => obstacles.update(measurements, r, mass_kg, dt_s),
        None => obstacles.update(&[None; N], &Mat3::identity(), mass_kg, dt_s),
    };
    for (i, m) in measurements.iter().enumerate() {
        match obstacles.status(i) {
            SlotStatus::Held => status.obstacles_held = status.obstacles_held.saturating_add(1),
            SlotStatus::Lost => status.obstacles_lost = status.obstacles_lost.saturating_add(1),
            _ => {}
        }
        status.reject(
            m.is_some() && r_body_to_ned.is_some() && obstacles.status(i) != SlotStatus::Measured,
        );
    }
    status.inside_influence_sphere = obstacles.any_inside();
    force
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacle_avoidance::ObstacleParams;

    #[test]
    fn a_bad_measurement_is_refused_and_the_slot_held() {
        let params = [ObstacleParams {
            enabled: true,
            alpha: 0.5,
            k_o_m_s2: 21.0,
        }];
        let mut o = ObstacleAvoidance::new(&params, 0.5, 10.0).unwrap();
        let r = Mat3::identity();
        let good = ObstacleMeasurement {
            bearing_body: Vec3::x(),
            w_ned_1_s: Vec3::new(-0.1, 0.0, 0.0),
        };
        let mut st = Status::default();
        repulsion(&mut o, &[Some(good)], Some(&r), 94.0, 0.01, &mut st);
        assert_eq!(st.rejected, 0);
        let bad = ObstacleMeasurement {
            bearing_body: Vec3::new(f32::NAN, 0.0, 0.0),
            ..good
        };
        let mut st = Status::default();
        let f = repulsion(&mut o, &[Some(bad)], Some(&r), 94.0, 0.01, &mut st);
        assert_eq!((st.rejected, st.obstacles_held), (1, 1));
        assert!(f.iter().all(|x| x.is_finite()));
        // Without an attitude nothing is measured, and nothing refused.
        let mut st = Status::default();
        repulsion(&mut o, &[Some(good)], None, 94.0, 0.01, &mut st);
        assert_eq!(st.rejected, 0);
    }
}
