//! The motion expected between two frames before they are measured: the rotation the gyros
//! saw over the frame interval, and the translation of the last pair.
//!
//! Lucas-Kanade converges only from within about its window times `2^levels` of the answer; a
//! vehicle turning at 1 rad/s moves the ground 12 px a frame at 25 Hz with our 300 px lens,
//! and a gust more. Starting the tracks where the prior puts them leaves the search only the
//! prior's error. The prior is eq (26)-(27) to first order (ofcore's
//! [`ofcore::affine_flow::AffineDisplacement::first_order`], its rotation terms): the rotation
//! part from this interval's rates, plus the last pair's translation part (its estimate less
//! the rotation part of its own rates), which changes little from frame to frame.

use ofcore::affine_flow::AffineDisplacement;
use ofcore::{Attitude, Vec3};

/// An expected `A|b` (centred coordinates, as [`crate::Estimate`]'s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// `A`, row-major.
    pub a: [[f64; 2]; 2],
    /// `b`, px.
    pub b_px: [f64; 2],
}

impl Prior {
    /// No motion.
    pub const IDENTITY: Self = Self {
        a: [[1.0, 0.0], [0.0, 1.0]],
        b_px: [0.0, 0.0],
    };

    /// The displacement the rotation at `omega_body_rad_s` over `dt_s` alone brings, for a lens
    /// of `f_px`.
    pub fn rotation(omega_body_rad_s: [f64; 3], dt_s: f64, f_px: f64) -> Self {
        let d = AffineDisplacement::first_order(
            &Attitude::level(),
            &Vec3::zeros(),
            &Vec3::new(
                omega_body_rad_s[0] as f32,
                omega_body_rad_s[1] as f32,
                omega_body_rad_s[2] as f32,
            ),
            1.0,
            f_px as f32,
            dt_s as f32,
        );
        let p = Self {
            a: [
                [f64::from(d.a.m11), f64::from(d.a.m12)],
                [f64::from(d.a.m21), f64::from(d.a.m22)],
            ],
            b_px: [f64::from(d.b_px.x), f64::from(d.b_px.y)],
        };
        if p.is_finite() {
            p
        } else {
            Self::IDENTITY
        }
    }

    /// This interval's rotation plus the translation of the last pair: `last` (its estimate)
    /// less `last_rotation` (the rotation part of its own rates).
    pub fn with_last_translation(self, last: &Self, last_rotation: &Self) -> Self {
        let p = Self {
            a: core::array::from_fn(|i| {
                core::array::from_fn(|j| self.a[i][j] + last.a[i][j] - last_rotation.a[i][j])
            }),
            b_px: core::array::from_fn(|i| self.b_px[i] + last.b_px[i] - last_rotation.b_px[i]),
        };
        if p.is_finite() {
            p
        } else {
            self
        }
    }

    /// Every term finite.
    pub fn is_finite(&self) -> bool {
        self.a
            .iter()
            .flatten()
            .chain(&self.b_px)
            .all(|x| x.is_finite())
    }

    /// Where the prior moves the centred point `(u, v)`.
    pub fn apply(&self, u: f64, v: f64) -> (f64, f64) {
        (
            self.a[0][0] * u + self.a[0][1] * v + self.b_px[0],
            self.a[1][0] * u + self.a[1][1] * v + self.b_px[1],
        )
    }

    /// The largest distance between where this map and `other` put the four corners of a
    /// `width x height` section (centred coordinates), px.
    pub fn corner_distance_px(&self, other: &Prior, width: u32, height: u32) -> f64 {
        let (hw, hh) = (f64::from(width) / 2.0, f64::from(height) / 2.0);
        [(-hw, -hh), (hw, -hh), (-hw, hh), (hw, hh)]
            .iter()
            .map(|&(u, v)| {
                let (a, b) = (self.apply(u, v), other.apply(u, v));
                ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
            })
            .fold(0.0, f64::max)
    }

    /// The inverse map, if `A` is invertible.
    pub fn inverse(&self) -> Option<Self> {
        let det = self.a[0][0] * self.a[1][1] - self.a[0][1] * self.a[1][0];
        if !(det.abs() > 1e-9 && det.is_finite()) {
            return None;
        }
        let a = [
            [self.a[1][1] / det, -self.a[0][1] / det],
            [-self.a[1][0] / det, self.a[0][0] / det],
        ];
        let b = [
            -(a[0][0] * self.b_px[0] + a[0][1] * self.b_px[1]),
            -(a[1][0] * self.b_px[0] + a[1][1] * self.b_px[1]),
        ];
        Some(Self { a, b_px: b })
    }
}

/// The prior of each pair of a stream: [`GyroPredictor::predict`] before the estimate with the
/// pair's mean rates, [`GyroPredictor::observe`] after it with its result.
#[derive(Debug, Clone, Default)]
pub struct GyroPredictor {
    /// The last pair's estimate and the rotation part of its rates.
    last: Option<(Prior, Prior)>,
    /// The rotation part of the pair being estimated.
    pending: Option<Prior>,
}

impl GyroPredictor {
    /// The prior of a pair over `dt_s` whose mean body rates were `omega_body_rad_s`, for a lens
    /// of `f_px`: its rotation, plus the last pair's translation when the last pair was
    /// estimated.
    pub fn predict(&mut self, omega_body_rad_s: [f64; 3], dt_s: f64, f_px: f64) -> Prior {
        let rotation = Prior::rotation(omega_body_rad_s, dt_s, f_px);
        self.pending = Some(rotation);
        match &self.last {
            Some((est, rot)) => rotation.with_last_translation(est, rot),
            None => rotation,
        }
    }

    /// The result of the pair just predicted: its estimate, or `None` when it failed (the next
    /// prior is the rotation alone).
    pub fn observe(&mut self, estimate: Option<&crate::Estimate>) {
        self.last = match (estimate, self.pending.take()) {
            (Some(e), Some(rot)) => Some((
                Prior {
                    a: e.a,
                    b_px: e.b_px,
                },
                rot,
            )),
            _ => None,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pitch_rate_shifts_the_image_and_the_inverse_undoes_a_prior() {
        // Pitching up (omega_y > 0) at 0.5 rad/s for 40 ms with f = 300 px: b_x = -f omega_y dt.
        let p = Prior::rotation([0.0, 0.5, 0.0], 0.04, 300.0);
        assert!((p.b_px[0] + 6.0).abs() < 1e-4, "{p:?}");
        let q = Prior {
            a: [[1.01, 0.02], [-0.01, 0.99]],
            b_px: [3.0, -2.0],
        };
        let inv = q.inverse().unwrap();
        let (u, v) = q.apply(10.0, -20.0);
        let (u0, v0) = inv.apply(u, v);
        assert!((u0 - 10.0).abs() < 1e-9 && (v0 + 20.0).abs() < 1e-9);
        let last = Prior {
            a: [[1.0, 0.0], [0.0, 1.0]],
            b_px: [2.0, 1.0],
        };
        let both = p.with_last_translation(&last, &Prior::IDENTITY);
        assert!((both.b_px[0] - (p.b_px[0] + 2.0)).abs() < 1e-12);
    }
}
