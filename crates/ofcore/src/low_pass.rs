//! The discrete low-pass filter that follows eq (28) ("a discrete low pass filter is used to
//! filter w*", Sec. V).
//!
//! First order, cut-off `f_c` Hz, discretised exactly for a zero-order-hold input over each
//! sample's own interval: `y += (1 - exp(-2 pi f_c dt)) (x - y)`. Because the gain is computed
//! from each `dt`, a varying frame interval (a dropped frame, jitter) does not change the
//! filter's time constant; a constant `dt` gives the textbook `alpha = 1 - exp(-dt/tau)`.

use crate::Vec3;

/// A first-order low-pass filter on a 3-vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass3 {
    cutoff_hz: f32,
    state: Option<Vec3>,
}

impl LowPass3 {
    /// A filter with cut-off `cutoff_hz`. A cut-off that is not a positive finite number
    /// (0, negative, NaN, infinity) makes the filter a pass-through.
    pub const fn new(cutoff_hz: f32) -> Self {
        Self {
            cutoff_hz,
            state: None,
        }
    }

    /// The cut-off frequency, Hz.
    pub fn cutoff_hz(&self) -> f32 {
        self.cutoff_hz
    }

    /// The gain `1 - exp(-2 pi f_c dt)` applied to a sample `dt_s` after the previous one.
    pub fn gain(&self, dt_s: f32) -> f32 {
        if !(self.cutoff_hz > 0.0 && self.cutoff_hz.is_finite()) {
            return 1.0;
        }
        1.0 - libm::expf(-core::f32::consts::TAU * self.cutoff_hz * dt_s)
    }

    /// Feed a sample taken `dt_s` seconds after the previous one; returns the filtered value.
    ///
    /// The first sample (or the first after [`reset`](Self::reset)) initialises the state. A
    /// non-finite sample, or a `dt_s` that is not a positive finite number, leaves the state
    /// unchanged and returns `None`.
    pub fn update(&mut self, x: &Vec3, dt_s: f32) -> Option<Vec3> {
        if !crate::all_finite(x) {
            return None;
        }
        let y = match self.state {
            None => *x,
            Some(y) => {
                if !(dt_s > 0.0 && dt_s.is_finite()) {
                    return None;
                }
                y + (x - y) * self.gain(dt_s)
            }
        };
        self.state = Some(y);
        Some(y)
    }

    /// The current output, if any sample was accepted since the last reset.
    pub fn value(&self) -> Option<Vec3> {
        self.state
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        self.state = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_matches_the_continuous_filter_for_any_dt_sequence() {
        // GIVEN a 1 Hz filter fed a unit step with irregular intervals
        let mut f = LowPass3::new(1.0);
        f.update(&Vec3::zeros(), 0.01);
        let dts = [0.01, 0.03, 0.005, 0.1, 0.02, 0.04, 0.0125];
        let mut t = 0.0;
        let mut y = Vec3::zeros();
        for dt in dts.iter().cycle().take(50) {
            y = f.update(&Vec3::new(1.0, -2.0, 0.5), *dt).unwrap();
            t += dt;
        }
        // THEN y = 1 - exp(-2 pi t) exactly (zero-order hold), whatever the intervals
        let expected = 1.0 - libm::expf(-core::f32::consts::TAU * t);
        assert!((y.x - expected).abs() < 1e-4, "{} vs {}", y.x, expected);
        assert!((y.y + 2.0 * expected).abs() < 2e-4);
    }

    #[test]
    fn bad_samples_are_refused_and_state_kept() {
        let mut f = LowPass3::new(5.0);
        assert_eq!(f.update(&Vec3::new(f32::NAN, 0.0, 0.0), 0.01), None);
        assert_eq!(f.value(), None);
        f.update(&Vec3::x(), 0.01);
        assert_eq!(f.update(&Vec3::zeros(), -1.0), None);
        assert_eq!(f.update(&Vec3::zeros(), f32::INFINITY), None);
        assert_eq!(f.value(), Some(Vec3::x()));
        f.reset();
        assert_eq!(f.value(), None);
    }

    #[test]
    fn non_positive_cutoff_passes_through() {
        let mut f = LowPass3::new(0.0);
        f.update(&Vec3::x(), 0.01);
        assert_eq!(f.update(&Vec3::y(), 0.01), Some(Vec3::y()));
    }
}
