//! How long the target search may still climb ([`super::params::TargetSearch`]). Not in the
//! paper (its simulator stops when the target leaves the view).
//!
//! The search climbs for `climb_s` once the target's hold time has run out. Counted from each
//! loss alone, a target glimpsed for a frame every few seconds (a sphere in the line of sight,
//! a marker at the edge of detection from high up) re-arms that climb at every glimpse, and the
//! vehicle climbs without bound: flown from the frames, `avoidance_two_obstacles` (whose first
//! sphere hides the pad at the start) climbed to 380 m in 120 s, the flow's brake, `k_P w`,
//! weaker with every metre (`w = v / h`).
//!
//! So the climb is a budget: each loss climbs while its time past the hold is within what is
//! left, and tracking earns the budget back, a second for a second, up to `climb_s`. A search
//! climbs at most `climb_s` in any stretch in which the target was not tracked for as long; a
//! first loss, or one after `climb_s` of tracking, climbs `climb_s`, as it did before (the same
//! steps: the test below).

use super::params::TargetSearch;

/// The search's climb budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SearchBudget {
    /// Climb left to the current (or next) loss, s.
    left_s: f32,
    /// Climb the current loss has used, s (its time past the hold at its last climbing step).
    used_s: f32,
}

impl SearchBudget {
    /// The whole budget: `climb_s`.
    pub(crate) fn new(p: &TargetSearch) -> Self {
        Self {
            left_s: p.climb_s,
            used_s: 0.0,
        }
    }

    /// True when the search climbs at a step at which the target has been lost for
    /// `lost_for_s` past its hold time.
    pub(crate) fn climbs(&mut self, lost_for_s: f32) -> bool {
        let climbs = lost_for_s > 0.0 && lost_for_s <= self.left_s;
        if climbs {
            self.used_s = lost_for_s;
        }
        climbs
    }

    /// A step of `dt_s` with the target's direction known (measured or held): the last loss's
    /// climb is paid, and the step earns its time back, up to `climb_s`.
    pub(crate) fn tracked(&mut self, p: &TargetSearch, dt_s: f32) {
        let left = (self.left_s - self.used_s).max(0.0);
        self.left_s = (left + dt_s.max(0.0)).min(p.climb_s);
        self.used_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 0.01;

    /// Steps climbed over `lost` steps of a loss (its time past the hold `k * DT`).
    fn climbed(b: &mut SearchBudget, lost: usize) -> usize {
        (1..=lost).filter(|&k| b.climbs(k as f32 * DT)).count()
    }

    #[test]
    fn a_first_loss_climbs_climb_s_as_the_loss_alone_did() {
        let p = TargetSearch::OURS;
        let mut b = SearchBudget::new(&p);
        (0..500).for_each(|_| b.tracked(&p, DT));
        // The rule before the budget: climb while 0 < lost <= climb_s, step for step.
        for k in 0..3000 {
            let lost = k as f32 * DT - 0.5;
            let before = lost > 0.0 && lost <= p.climb_s;
            assert_eq!(b.climbs(lost), before, "step {k}");
        }
    }

    #[test]
    fn glimpses_of_the_target_do_not_re_arm_the_climb() {
        let p = TargetSearch::OURS;
        let mut b = SearchBudget::new(&p);
        // Lost for 4 s at a time, seen for one step between: 40 losses, 160 s lost.
        let mut total = 0;
        for _ in 0..40 {
            total += climbed(&mut b, 400);
            b.tracked(&p, DT);
        }
        // The climb of the whole stretch is the budget and what the glimpses earned back.
        let budget_steps = (p.climb_s / DT) as usize;
        assert!(total <= budget_steps + 40 + 1, "{total} steps climbed");
        assert!(total >= budget_steps - 1, "{total} steps climbed");
    }

    #[test]
    fn tracking_earns_the_budget_back_a_second_for_a_second() {
        let p = TargetSearch::OURS;
        let mut b = SearchBudget::new(&p);
        // Spend it all, then track 3 s: the next loss climbs 3 s.
        assert_eq!(climbed(&mut b, 2000), 1000);
        (0..300).for_each(|_| b.tracked(&p, DT));
        let steps = climbed(&mut b, 2000);
        assert!((299..=301).contains(&steps), "{steps}");
        // Tracked for longer than climb_s: the whole budget again.
        (0..2000).for_each(|_| b.tracked(&p, DT));
        assert_eq!(b, SearchBudget::new(&p));
        // A bad step's time (none, or negative) earns nothing.
        climbed(&mut b, 2000);
        b.tracked(&p, -5.0);
        assert_eq!(climbed(&mut b, 2000), 0);
        b.tracked(&p, f32::NAN);
        assert_eq!(climbed(&mut b, 2000), 0);
    }
}
