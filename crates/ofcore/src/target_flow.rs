//! The translational flow from the target's bearing and the height's rate (ours: the paper
//! measures its flow on the ground only).
//!
//! ## Derivation
//!
//! The target lies on the ground (the plane `z = 0`, NED) at `r = t - x` from the vehicle,
//! `r_z = h` its height. Its direction `R p` (NED, unit) gives `q = (r_x, r_y) / r_z`, the
//! target's offset on the ground per metre of height, so `r_xy = h q`. The target does not
//! move: `r_dot = -v`, and the flow of eq (5)-(7) along the vertical, `w = -v / h`, is
//!
//! ```text
//! w_xy = r_dot_xy / h = (h_dot q + h q_dot) / h = q_dot + w_z q,    w_z = h_dot / h
//! ```
//!
//! with `w_z = d(ln h)/dt` the height's rate ([`crate::height_flow`]). Neither term needs the
//! height's scale: a height off by a constant factor (a marker's size off by 1 %) gives the
//! same flow. `q_dot` is differenced between fresh bearings and low-passed like the flow
//! ([`crate::low_pass`], the flow's cut-off) so that it stands beside `w_z` with the same lag.
//!
//! Its noise is the direction's, differenced: the bearing's error and the attitude's (`R p`
//! takes both), about `sigma sqrt(2) / dt` before the filter for a white error of `sigma` rad
//! between fresh directions `dt` apart (at 25 Hz, 1 mrad gives 0.035 1/s; an attitude noise of
//! 10 mrad, 0.35 1/s). A moving target gives the flow relative to it.
//!
//! Where the ground's texture fails the estimator (a landing pad's few large cells filling
//! the section in the last metres, README), the target is seen best: its bearing is measured
//! to a few tenths of a milliradian there. The controller flies on this flow in place of a
//! ground flow refused while the target is seen (the controller's
//! `no_flow.from_target_below_m`).

use crate::low_pass::LowPass3;
use crate::Vec3;

/// The target's direction must be at least this close to the vertical (the cosine of its
/// angle from `e_z`) for `q`: 0.866, 30 degrees off the vertical. Ours. There `q`'s error is
/// at most 4/3 of the bearing's (`d q / d angle = 1 / cos^2`), and the height rate's error
/// enters `w_xy` times `|q|`, at most `tan 30 deg = 0.58`. At 60 degrees (0.5, the first
/// version) that factor reaches 1.7: in the avoidance campaign, where the vehicle comes down
/// beside the pad, a jump of the pad's measured height at 0.5 m (0.54 to 0.60 m as the
/// detection changed markers) with the target 52 degrees off the vertical put a spike of 1 1/s
/// into `w_xy`, which set off the oscillation that ended in the hard touchdowns (README).
pub const MIN_COS_FROM_VERTICAL: f32 = 0.866;

/// `w` (NED, 1/s) from the fresh target directions and the height's rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetFlow {
    /// `q_dot`, low-passed (its z component zero).
    filter: LowPass3,
    /// The last fresh `q`, and the time since it, s.
    last: Option<([f32; 2], f32)>,
}

impl TargetFlow {
    /// `q_dot` filtered with cut-off `cutoff_hz` (the flow's: [`LowPass3::new`]).
    pub const fn new(cutoff_hz: f32) -> Self {
        Self {
            filter: LowPass3::new(cutoff_hz),
            last: None,
        }
    }

    /// Advance by `dt_s` with this step's fresh target direction `dir_ned` (NED, unit; `None`
    /// when none was measured) and the height's rate `w_z_1_s` (1/s, from
    /// [`crate::height_flow`]). Returns `w` while the last fresh direction is at most
    /// `max_gap_s` old, two of them at most `max_gap_s` apart have been differenced since the
    /// gap before them, and `w_z_1_s` is given; `None` otherwise. A direction that is not
    /// finite or is farther than [`MIN_COS_FROM_VERTICAL`] from the vertical counts as none.
    pub fn update(
        &mut self,
        dir_ned: Option<Vec3>,
        w_z_1_s: Option<f32>,
        dt_s: f32,
        max_gap_s: f32,
    ) -> Option<Vec3> {
        let step_ok = dt_s >= 0.0 && dt_s.is_finite();
        if let Some((_, since_s)) = self.last.as_mut() {
            *since_s += if step_ok { dt_s } else { 0.0 };
        }
        match (dir_ned.and_then(ground_offset), self.last) {
            (Some(q), Some((q_last, since_s))) if since_s <= max_gap_s => {
                // Two directions of one instant: the later stands.
                if since_s > 0.0 {
                    let q_dot = Vec3::new(q[0] - q_last[0], q[1] - q_last[1], 0.0) / since_s;
                    self.filter.update(&q_dot, since_s);
                }
                self.last = Some((q, 0.0));
            }
            (Some(q), _) => {
                self.filter.reset();
                self.last = Some((q, 0.0));
            }
            (None, Some((_, since_s))) if since_s > max_gap_s => self.reset(),
            (None, _) => {}
        }
        let (q_dot, (q, _), w_z) = (self.filter.value()?, self.last?, w_z_1_s?);
        let w = Vec3::new(q_dot.x + w_z * q[0], q_dot.y + w_z * q[1], w_z);
        crate::all_finite(&w).then_some(w)
    }

    /// Forget the directions and the filter.
    pub fn reset(&mut self) {
        self.filter.reset();
        self.last = None;
    }
}

/// `q = (d_x, d_y) / d_z` of a direction `d` (NED) within [`MIN_COS_FROM_VERTICAL`] of the
/// vertical (any length: its cosine is taken of the unit vector); none otherwise.
fn ground_offset(d: Vec3) -> Option<[f32; 2]> {
    let n = d.norm();
    let ok = crate::all_finite(&d) && n > 0.0 && d.z >= MIN_COS_FROM_VERTICAL * n;
    ok.then(|| [d.x / d.z, d.y / d.z])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direction to a target at the origin from `x` (NED), unit.
    fn dir(x: Vec3) -> Vec3 {
        (-x).normalize()
    }

    #[test]
    fn a_constant_velocity_descent_gives_minus_v_over_h() {
        // GIVEN a vehicle at 2 m moving at (0.3, -0.2, 0.5) m/s (descending) beside the
        // target, its direction and height rate every 0.04 s, a 100 Hz loop
        let v = Vec3::new(0.3, -0.2, 0.5);
        let mut x = Vec3::new(-0.4, 0.3, -2.0);
        let mut f = TargetFlow::new(2.0);
        let mut w = None;
        for k in 0..80 {
            let fresh = k % 4 == 0;
            let h = -x.z;
            // d(ln h)/dt exactly, as the height's rate gives it.
            let w_z = -v.z / h;
            w = f.update(fresh.then(|| dir(x)), Some(w_z), 0.01, 1.0);
            x += v * 0.01;
        }
        // THEN the flow is -v/h within the filter's lag of h's change (h falls 20 % in 0.8 s)
        let h = -x.z;
        let w = w.unwrap();
        let truth = -v / h;
        assert!(
            (w - truth).norm() < 0.05 * truth.norm(),
            "{w:?} against {truth:?}"
        );
    }

    #[test]
    fn a_hover_beside_the_target_gives_no_flow() {
        let x = Vec3::new(0.5, -0.5, -1.5);
        let mut f = TargetFlow::new(2.0);
        let w = (0..20).map(|_| f.update(Some(dir(x)), Some(0.0), 0.04, 1.0));
        assert!(w.last().flatten().unwrap().norm() < 1e-6);
    }

    #[test]
    fn without_two_directions_a_height_rate_or_one_within_30_degrees_of_the_vertical_none() {
        let x = Vec3::new(0.5, 0.0, -1.0);
        let mut f = TargetFlow::new(2.0);
        assert_eq!(f.update(Some(dir(x)), Some(0.1), 0.04, 1.0), None);
        assert!(f.update(Some(dir(x)), Some(0.1), 0.04, 1.0).is_some());
        // No height rate.
        assert_eq!(f.update(None, None, 0.04, 1.0), None);
        // A gap past max_gap_s forgets the directions.
        assert_eq!(f.update(None, Some(0.1), 2.0, 1.0), None);
        assert_eq!(f.update(Some(dir(x)), Some(0.1), 0.04, 1.0), None);
        // 31 and 70 degrees off the vertical, NaN, zero, above the horizon: none, and a gap.
        let mut f = TargetFlow::new(2.0);
        let bad = [
            Vec3::new(0.0, 0.601, 1.0),
            Vec3::new(1.0, 0.0, 0.36),
            Vec3::new(f32::NAN, 0.0, 1.0),
            Vec3::zeros(),
            Vec3::new(0.0, 0.0, -1.0),
        ];
        for d in bad {
            assert_eq!(f.update(Some(d), Some(0.1), 0.04, 1.0), None, "{d:?}");
        }
        assert_eq!(f.last, None);
        // 29 degrees off the vertical: a flow from the second direction.
        let x = Vec3::new(0.0, 0.554, -1.0);
        assert_eq!(f.update(Some(dir(x)), Some(0.1), 0.04, 1.0), None);
        assert!(f.update(Some(dir(x)), Some(0.1), 0.04, 1.0).is_some());
    }

    #[test]
    fn a_bad_step_leaves_the_state_as_it_was() {
        let x = Vec3::new(0.5, 0.0, -1.0);
        let mut f = TargetFlow::new(2.0);
        f.update(Some(dir(x)), Some(0.0), 0.04, 1.0);
        let before = f;
        for dt in [f32::NAN, -1.0, f32::INFINITY] {
            f.update(None, Some(0.0), dt, 1.0);
            assert_eq!(f, before, "{dt}");
        }
    }
}
