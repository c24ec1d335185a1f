//! The two gates a flow sample passes after eq (28): a stuck-sensor check and an innovation
//! gate against the filtered flow.

use crate::Vec3;

/// A flow sensor that repeats its sample bit for bit is stuck.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StuckDetector {
    last_bits: Option<[u32; 3]>,
    identical: u8,
}

impl StuckDetector {
    pub const fn new() -> Self {
        Self {
            last_bits: None,
            identical: 0,
        }
    }

    /// `Some(w)` unless `w` is the same bits as the last `max_identical` samples (0: never
    /// stuck). Returns the sample kept and whether the sensor is stuck.
    pub fn check(&mut self, w: Vec3, max_identical: u8) -> (Option<Vec3>, bool) {
        if max_identical == 0 {
            return (Some(w), false);
        }
        let bits = [w.x.to_bits(), w.y.to_bits(), w.z.to_bits()];
        if self.last_bits == Some(bits) {
            self.identical = self.identical.saturating_add(1);
        } else {
            self.identical = 0;
        }
        self.last_bits = Some(bits);
        if self.identical >= max_identical {
            (None, true)
        } else {
            (Some(w), false)
        }
    }
}

/// What the innovation gate decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum GateVerdict {
    /// Within the gate (or nothing to compare with).
    Pass,
    /// An outlier: refused.
    Refused,
    /// Refused too often in a row: accepted, and the filter must restart on it.
    Reopened,
}

/// Refuses a sample farther than `max_innovation` from the filtered flow, unless more than
/// `reopen_after` were refused in a row (then a real jump must not lock the flow out), or the
/// filtered flow is stale, older than `validity.max_gate_reference_age_s` (then it is no
/// reference: the flow moved while no sample came, by more than a frame's motion near the
/// ground, and the sample restarts the filter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct InnovationGate {
    refused_in_a_row: u8,
}

impl InnovationGate {
    pub const fn new() -> Self {
        Self {
            refused_in_a_row: 0,
        }
    }

    /// `filtered` is the filtered flow, `stale` true when it is older than its bound.
    pub fn check(
        &mut self,
        w: &Vec3,
        filtered: Option<Vec3>,
        stale: bool,
        max_innovation_1_s: f32,
        reopen_after: u8,
    ) -> GateVerdict {
        match filtered {
            Some(f) if (w - f).norm() > max_innovation_1_s => {
                if stale {
                    self.refused_in_a_row = 0;
                    return GateVerdict::Reopened;
                }
                self.refused_in_a_row = self.refused_in_a_row.saturating_add(1);
                if self.refused_in_a_row > reopen_after {
                    self.refused_in_a_row = 0;
                    GateVerdict::Reopened
                } else {
                    GateVerdict::Refused
                }
            }
            _ => {
                self.refused_in_a_row = 0;
                GateVerdict::Pass
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_sample_is_stuck_after_max_identical_repeats() {
        let mut s = StuckDetector::new();
        let w = Vec3::new(0.1, 0.2, 0.3);
        for _ in 0..=2 {
            assert_eq!(s.check(w, 3), (Some(w), false));
        }
        assert_eq!(s.check(w, 3), (None, true));
        let w2 = Vec3::new(0.1, 0.2, 0.31);
        assert_eq!(s.check(w2, 3), (Some(w2), false));
        // 0 turns it off.
        let mut off = StuckDetector::new();
        assert!((0..100).all(|_| off.check(w, 0) == (Some(w), false)));
    }

    #[test]
    fn the_gate_refuses_outliers_then_reopens() {
        let mut g = InnovationGate::new();
        let f = Some(Vec3::zeros());
        let far = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(g.check(&far, None, false, 0.5, 2), GateVerdict::Pass);
        assert_eq!(
            g.check(&Vec3::new(0.4, 0.0, 0.0), f, false, 0.5, 2),
            GateVerdict::Pass
        );
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Refused);
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Refused);
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Reopened);
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Refused);
        // Infinite: off.
        assert_eq!(g.check(&far, f, false, f32::INFINITY, 2), GateVerdict::Pass);
    }

    #[test]
    fn a_stale_filtered_flow_refuses_nothing_and_restarts_the_filter() {
        let mut g = InnovationGate::new();
        let f = Some(Vec3::zeros());
        let far = Vec3::new(1.0, 0.0, 0.0);
        // A stale reference: the far sample restarts the filter, and the count starts again.
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Refused);
        assert_eq!(g.check(&far, f, true, 0.5, 2), GateVerdict::Reopened);
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Refused);
        assert_eq!(g.check(&far, f, false, 0.5, 2), GateVerdict::Refused);
        // A near one passes as it would with a fresh reference (the filter goes on).
        let near = Vec3::new(0.4, 0.0, 0.0);
        assert_eq!(g.check(&near, f, true, 0.5, 2), GateVerdict::Pass);
    }
}
