//! Time in the loop: the latency queues of the measurements and the mean of the IMU rates over
//! a frame interval.

use crate::vehicle::V3;
use std::collections::VecDeque;

/// A delay line: what was pushed at `t` comes out at `t + latency`.
#[derive(Debug, Clone)]
pub struct Delay<T> {
    latency_s: f64,
    queue: VecDeque<(f64, T)>,
}

impl<T: Copy> Delay<T> {
    /// A delay of `latency_s`.
    pub fn new(latency_s: f64) -> Self {
        Self {
            latency_s,
            queue: VecDeque::new(),
        }
    }

    /// A sample taken at `t_s`.
    pub fn push(&mut self, t_s: f64, x: T) {
        self.queue.push_back((t_s + self.latency_s, x));
    }

    /// The newest sample available at `t_s`, dropping older ones.
    pub fn pop_latest(&mut self, t_s: f64) -> Option<T> {
        let mut out = None;
        while let Some((t, x)) = self.queue.front().copied() {
            if t <= t_s + 1e-12 {
                out = Some(x);
                self.queue.pop_front();
            } else {
                break;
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
        assert_eq!(d.pop_latest(0.06), Some(2));
        assert_eq!(d.pop_latest(1.0), None);
    }
}
