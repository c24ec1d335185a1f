//! `Held<T>`: a signal's last valid value, standing in for a missing one for a hold time.

use super::status::SignalStatus;

/// The last valid value of a signal and its age.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Held<T: Copy> {
    value: Option<T>,
    age_s: f32,
}

impl<T: Copy> Held<T> {
    /// Nothing seen yet.
    pub(crate) const fn empty() -> Self {
        Self {
            value: None,
            age_s: 0.0,
        }
    }

    /// Time since the last valid value, s.
    pub(crate) fn age_s(&self) -> f32 {
        self.age_s
    }

    /// Advance by `dt_s` and take the new measurement if any; returns the value in force.
    pub(crate) fn step(
        &mut self,
        fresh: Option<T>,
        dt_s: f32,
        hold_s: f32,
    ) -> (Option<T>, SignalStatus) {
        if let Some(v) = fresh {
            self.value = Some(v);
            self.age_s = 0.0;
            return (Some(v), SignalStatus::Fresh);
        }
        self.age_s += dt_s;
        match self.value {
            Some(v) if self.age_s <= hold_s => (Some(v), SignalStatus::Held),
            _ => (None, SignalStatus::Lost),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresh_then_held_for_the_hold_time_then_lost() {
        let mut h = Held::<f32>::empty();
        assert_eq!(h.step(None, 0.1, 0.25), (None, SignalStatus::Lost));
        assert_eq!(
            h.step(Some(3.0), 0.1, 0.25),
            (Some(3.0), SignalStatus::Fresh)
        );
        assert_eq!(h.step(None, 0.1, 0.25), (Some(3.0), SignalStatus::Held));
        assert_eq!(h.step(None, 0.1, 0.25), (Some(3.0), SignalStatus::Held));
        assert_eq!(h.step(None, 0.1, 0.25), (None, SignalStatus::Lost));
        assert!((h.age_s() - 0.3).abs() < 1e-6);
        // A fresh value restarts the clock.
        assert_eq!(h.step(Some(4.0), 0.1, 0.25).1, SignalStatus::Fresh);
        assert_eq!(h.age_s(), 0.0);
    }
}
