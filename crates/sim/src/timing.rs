//! Time in the loop: the latency queues of the measurements and the mean of the IMU rates over
//! a frame interval.

use crate::vehicle::V3;
use std::collections::VecDeque;

/// A delay line: what was exposed at `t` arrives at `t + latency` (plus its own jitter), in
/// the order of arrival, which need not be the order of exposure.
#[derive(Debug, Clone)]
pub struct Delay<T> {
    latency_s: f64,
    /// A sample whose delay exceeds this is dropped (0: none is).
    drop_late_s: f64,
    /// `(arrival, exposure, sample)`, sorted by arrival.
    queue: VecDeque<(f64, f64, T)>,
}

impl<T: Copy> Delay<T> {
    /// A delay of `latency_s`.
    pub fn new(latency_s: f64) -> Self {
        Self {
            latency_s,
            drop_late_s: 0.0,
            queue: VecDeque::new(),
        }
    }

    /// Drop every sample whose delay exceeds `drop_late_s` (0: none).
    pub fn dropping_after(self, drop_late_s: f64) -> Self {
        Self {
            drop_late_s,
            ..self
        }
    }

    /// A sample exposed at `t_s`.
    pub fn push(&mut self, t_s: f64, x: T) {
        self.push_jittered(t_s, 0.0, x);
    }

    /// A sample exposed at `t_s` whose delay is the latency plus `jitter_s` (the sum at least
    /// 0): it arrives after every sample due no later, or never when its delay exceeds the
    /// drop threshold.
    pub fn push_jittered(&mut self, t_s: f64, jitter_s: f64, x: T) {
        let delay = (self.latency_s + jitter_s).max(0.0);
        if self.drop_late_s > 0.0 && delay > self.drop_late_s {
            return;
        }
        let arrival = t_s + delay;
        let at = self.queue.partition_point(|(a, _, _)| *a <= arrival);
        self.queue.insert(at, (arrival, t_s, x));
    }

    /// The newest-exposed sample arrived by `t_s` with its exposure time; the others arrived
    /// with it are dropped (a consumer takes the newest frame it has).
    pub fn pop_latest(&mut self, t_s: f64) -> Option<(f64, T)> {
        let mut out: Option<(f64, T)> = None;
        while let Some((arrival, exposure, x)) = self.queue.front().copied() {
            if arrival > t_s + 1e-12 {
                break;
            }
            self.queue.pop_front();
            if out.is_none_or(|(e, _)| exposure >= e) {
                out = Some((exposure, x));
            }
        }
        out
    }
}

/// The mean of the IMU rates over a frame interval, by the trapezoid rule over the samples from
/// the one at the earlier frame to the one at the later.
#[derive(Debug, Default, Clone, Copy)]
pub struct RateMean {
    first: Option<V3>,
    last: Option<V3>,
    sum: V3,
    n: u32,
}

impl RateMean {
    /// One IMU sample.
    pub fn add(&mut self, omega: V3) {
        if self.first.is_none() {
            self.first = Some(omega);
        } else {
            self.sum += omega;
            self.n += 1;
        }
        self.last = Some(omega);
    }

    /// The mean since the last restart (the last sample alone if there is only one).
    pub fn mean(&self) -> Option<V3> {
        match (self.first, self.last) {
            (Some(first), Some(last)) if self.n > 0 => {
                Some((first * 0.5 + self.sum - last * 0.5) / f64::from(self.n))
            }
            (_, last) => last,
        }
    }

    /// A new interval, from the last sample.
    pub fn restart(&mut self) {
        *self = Self {
            first: self.last,
            last: self.last,
            sum: V3::zeros(),
            n: 0,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_mean_is_the_trapezoid_over_the_frame_interval() {
        let mut m = RateMean::default();
        assert_eq!(m.mean(), None);
        m.add(V3::new(1.0, 0.0, 0.0));
        // One sample: itself.
        assert_eq!(m.mean(), Some(V3::new(1.0, 0.0, 0.0)));
        m.restart();
        // From the sample at the earlier frame, (1, 0, 0), to the one at the later in four
        // steps: x a ramp 1..5, whose trapezoid mean is exact (3); y 0, -2, -3, -4, -5 and z 0,
        // 0.5, ...: the end samples count half.
        for w in [2.0, 3.0, 4.0, 5.0] {
            m.add(V3::new(w, -w, 0.5));
        }
        let mean = m.mean().unwrap();
        let expected = V3::new(3.0, (-14.0 + 2.5) / 4.0, (2.0 - 0.25) / 4.0);
        assert!((mean - expected).norm() < 1e-12, "{mean:?}");
        // The next interval starts from the last sample.
        m.restart();
        m.add(V3::new(7.0, -7.0, 0.5));
        let mean = m.mean().unwrap();
        assert!((mean - V3::new(6.0, -6.0, 0.5)).norm() < 1e-12, "{mean:?}");
    }

    #[test]
    fn a_delay_gives_the_newest_sample_due() {
        let mut d = Delay::new(0.05);
        d.push(0.0, 1);
        d.push(0.01, 2);
        assert_eq!(d.pop_latest(0.04), None);
        assert_eq!(d.pop_latest(0.06), Some((0.01, 2)));
        assert_eq!(d.pop_latest(1.0), None);
    }

    #[test]
    fn jitter_reorders_arrivals_and_the_newest_exposure_wins_a_step() {
        let mut d = Delay::new(0.1);
        // Exposed at 0.0 with +30 ms, at 0.02 with -20 ms: the later frame arrives first
        d.push_jittered(0.0, 0.03, 'a');
        d.push_jittered(0.02, -0.02, 'b');
        assert_eq!(d.pop_latest(0.1), Some((0.02, 'b')));
        // ... and the earlier one after it: delivered late, out of order
        assert_eq!(d.pop_latest(0.13), Some((0.0, 'a')));
        // Two due in one step: the newest exposure
        d.push_jittered(0.2, 0.02, 'c');
        d.push_jittered(0.21, 0.0, 'd');
        assert_eq!(d.pop_latest(0.4), Some((0.21, 'd')));
        // A negative total delay is none
        d.push_jittered(0.5, -1.0, 'e');
        assert_eq!(d.pop_latest(0.5), Some((0.5, 'e')));
        // Too late: dropped
        let mut d = Delay::new(0.1).dropping_after(0.12);
        d.push_jittered(0.0, 0.03, 'f');
        d.push_jittered(0.0, 0.01, 'g');
        assert_eq!(d.pop_latest(1.0), Some((0.0, 'g')));
        assert_eq!(d.pop_latest(2.0), None);
    }
}
