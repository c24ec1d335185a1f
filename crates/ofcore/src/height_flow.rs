//! The vertical translational flow from a measured height's rate (ours: the paper measures no
//! height).
//!
//! ## Derivation
//!
//! Over flat ground (the plane `z = 0`, NED) the distance of eq (5) along the vertical is the
//! height `h = -z`, and the flow's vertical component is `w_z = -v_z / h` (eq (5)-(7):
//! `w = -v / d`). With `v_z = -h_dot`:
//!
//! ```text
//! w_z = h_dot / h = d(ln h) / dt
//! ```
//!
//! so two heights `h_0`, `h_1` measured `dt` apart give `w_z = ln(h_1 / h_0) / dt` over that
//! interval, whatever the height's scale: a height measured with a constant relative error
//! (a marker's size off by 1 %, [`crate::marker_height`]) gives the same `w_z`. The rate is
//! then low-passed like the flow (the filter of [`crate::low_pass`], the flow's cut-off) so
//! that it stands beside the filtered flow with the same lag.
//!
//! The controller flies on it in place of a held flow's vertical component near the ground: a
//! flow held there is the last one measured, and the vehicle may have turned from a descent to
//! a climb or back since; the height says which.

use crate::low_pass::LowPass3;
use crate::Vec3;

/// `w_z` (NED, 1/s) from the fresh heights of a height measurement, low-passed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightFlow {
    filter: LowPass3,
    /// The last fresh height, m, and the time since it, s.
    last: Option<(f32, f32)>,
}

impl HeightFlow {
    /// Filtered with cut-off `cutoff_hz` (the flow's: [`LowPass3::new`]).
    pub const fn new(cutoff_hz: f32) -> Self {
        Self {
            filter: LowPass3::new(cutoff_hz),
            last: None,
        }
    }

    /// Advance by `dt_s` with this step's fresh height `height_m` (m, `None` when none was
    /// measured). Returns `w_z`, 1/s, while the last fresh height is at most `max_gap_s` old
    /// and two fresh heights at most `max_gap_s` apart have been differenced since the gap
    /// before them; `None` otherwise. A height that is not a positive finite number counts as
    /// none.
    pub fn update(&mut self, height_m: Option<f32>, dt_s: f32, max_gap_s: f32) -> Option<f32> {
        let step_ok = dt_s >= 0.0 && dt_s.is_finite();
        if let Some((_, since_s)) = self.last.as_mut() {
            *since_s += if step_ok { dt_s } else { 0.0 };
        }
        let fresh = height_m.filter(|h| *h > 0.0 && h.is_finite());
        match (fresh, self.last) {
            (Some(h), Some((h_last, since_s))) if since_s <= max_gap_s => {
                // Two heights of one instant: the later stands.
                if since_s > 0.0 {
                    let w_z = libm::logf(h / h_last) / since_s;
                    self.filter.update(&Vec3::new(0.0, 0.0, w_z), since_s);
                }
                self.last = Some((h, 0.0));
            }
            (Some(h), _) => {
                self.filter.reset();
                self.last = Some((h, 0.0));
            }
            (None, Some((_, since_s))) if since_s > max_gap_s => {
                self.filter.reset();
                self.last = None;
            }
            (None, _) => {}
        }
        self.filter.value().map(|w| w.z)
    }

    /// Forget the heights and the filter.
    pub fn reset(&mut self) {
        self.filter.reset();
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Heights of a vehicle at `h0_m` moving vertically at `h_dot_m_s` (up), one every four
    /// 0.01 s steps (25 Hz frames), for `steps` steps, unfiltered; returns the last `w_z`.
    fn fly(h0_m: f32, h_dot_m_s: f32, steps: usize) -> Option<f32> {
        let mut f = HeightFlow::new(0.0);
        let mut out = None;
        for k in 0..steps {
            let h = (k % 4 == 0).then_some(h0_m + h_dot_m_s * k as f32 * 0.01);
            out = f.update(h, 0.01, 1.0);
        }
        out
    }

    #[test]
    fn a_steady_climb_or_descent_gives_its_flow() {
        // GIVEN heights every 0.04 s of a vehicle falling or climbing
        for (h0, h_dot) in [(0.5f32, -1.0f32), (0.2, 0.5), (10.0, -2.0)] {
            let w_z = fly(h0, h_dot, 20).unwrap();
            // THEN w_z is ln(h1 / h0) / dt over the last interval (steps 12 and 16): about
            // h_dot / h, negative when falling
            let (h1, h2) = (h0 + h_dot * 0.12, h0 + h_dot * 0.16);
            let expected = libm::logf(h2 / h1) / 0.04;
            assert!(
                (w_z - expected).abs() < 1e-3 * expected.abs(),
                "{w_z} {expected}"
            );
            assert!((w_z - h_dot / (0.5 * (h1 + h2))).abs() < 0.01 * expected.abs());
            assert_eq!(w_z.signum(), h_dot.signum());
        }
    }

    #[test]
    fn a_constant_relative_error_of_the_height_changes_nothing() {
        let mut a = HeightFlow::new(2.0);
        let mut b = HeightFlow::new(2.0);
        for k in 0..20 {
            let h = 0.4 - 0.01 * k as f32;
            let (wa, wb) = (
                a.update(Some(h), 0.04, 1.0),
                b.update(Some(1.03 * h), 0.04, 1.0),
            );
            assert_eq!(wa.is_some(), k > 0);
            if let (Some(wa), Some(wb)) = (wa, wb) {
                assert!((wa - wb).abs() < 1e-4, "{wa} {wb}");
            }
        }
    }

    #[test]
    fn a_gap_longer_than_allowed_forgets_and_starts_again() {
        let mut f = HeightFlow::new(2.0);
        assert_eq!(f.update(Some(0.4), 0.04, 0.5), None);
        assert!(f.update(Some(0.39), 0.04, 0.5).is_some());
        // Held for up to the gap, then none.
        assert!(f.update(None, 0.4, 0.5).is_some());
        assert_eq!(f.update(None, 0.2, 0.5), None);
        // A fresh height after the gap is not differenced against the old one.
        assert_eq!(f.update(Some(0.1), 0.04, 0.5), None);
        assert!(f.update(Some(0.1), 0.04, 0.5).is_some());
    }

    #[test]
    fn bad_heights_and_steps_are_ignored() {
        let mut f = HeightFlow::new(2.0);
        f.update(Some(0.4), 0.04, 1.0);
        let w = f.update(Some(0.38), 0.04, 1.0).unwrap();
        for bad in [f32::NAN, 0.0, -1.0, f32::INFINITY] {
            assert_eq!(f.update(Some(bad), 0.04, 1.0), Some(w));
        }
        for bad_dt in [f32::NAN, -1.0, f32::INFINITY] {
            assert_eq!(f.update(None, bad_dt, 1.0), Some(w));
        }
        let w = f.update(Some(0.37), 0.04, 1.0).unwrap();
        assert!(w.is_finite() && w < 0.0, "{w}");
        f.reset();
        assert_eq!(f.update(None, 0.04, 1.0), None);
    }
}
