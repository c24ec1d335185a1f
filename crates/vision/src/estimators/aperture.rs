//! The precision of a fit of Lucas-Kanade tracks with the aperture problem counted, for the
//! quality of `lk` and `klt` (and `lk-ecc`'s LK).
//!
//! The fit's corner sigma ([`super::fit`]) takes every track's error as round: the same in
//! every direction. A window whose texture runs one way (a streak, a row, an edge) pins the
//! track across it only; along it the track slides, and under a deformation (a scale, a turn)
//! every track on texture of one orientation slides the same way, so that the fit agrees with
//! its tracks and is still off. Measured on a macro photo of streaks (`cargo run --release -p
//! ofvision --example photo_suite`): 10 % scales 1.05-1.28 px off at the section's corners,
//! where the round corner sigma was 0.18-0.21 px (quality 74-94).
//!
//! Here each track's error is shaped as Lucas-Kanade's own covariance, the inverse of its
//! window's structure tensor `G = sum grad I grad I^T`, scaled so that across its strongest
//! direction it is the fit's residual `s`: `C_i = s^2 lambda_max(G_i) G_i^-1`. The affine's
//! covariance is then `(sum J_i^T C_i^-1 J_i)^-1` (`J_i` the fit's Jacobian at the track), and
//! the sigma is the largest standard deviation it gives at a section's corner. For round
//! windows (`G` a multiple of the identity) it is the fit's corner sigma; on streaks, larger.
//!
//! Departure from a weighted refinement: the sigma lowers the estimate's quality (it stands for
//! the fit's corner sigma when larger); it neither moves the estimate nor refuses it, so that
//! no flight changes (a scenario that wants such estimates kept out raises
//! `controller.validity.min_flow_quality`). Not through a lens (the windows would be of the
//! distorted frame).

use crate::{Estimate, GrayImage};
use nalgebra::{Matrix2, Matrix6, SMatrix};
use opencv::core::{Point2f, Vector};

/// The fit's Jacobian at centred `(u, v)`: the displacement's two rows over
/// `(a11, a12, b1, a21, a22, b2)`.
fn jacobian(u: f64, v: f64) -> SMatrix<f64, 2, 6> {
    SMatrix::<f64, 2, 6>::from_row_slice(&[u, v, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, u, v, 1.0])
}

/// The structure tensor of the `window x window` window of `img` about `(x, y)` (central
/// differences, gray levels^2 / px^2 summed); none when the window leaves the frame.
fn structure_tensor(img: &GrayImage, x: f32, y: f32, window: i32) -> Option<Matrix2<f64>> {
    let (w, h) = (img.width as i32, img.height as i32);
    let (cx, cy) = (x.round() as i32, y.round() as i32);
    let r = window / 2;
    if cx - r - 1 < 0 || cy - r - 1 < 0 || cx + r + 1 >= w || cy + r + 1 >= h {
        return None;
    }
    // Row `j` from column `cx - r - 1` to `cx + r + 1` (inside the frame, checked above).
    let (x0, len) = ((cx - r - 1) as usize, (2 * r + 3) as usize);
    let row = |j: i32| {
        let start = j as usize * w as usize + x0;
        img.data.get(start..start + len).unwrap_or(&[])
    };
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for j in cy - r..=cy + r {
        let (above, here, below) = (row(j - 1), row(j), row(j + 1));
        // Window column `k` is row index `k + 1`: its neighbours `k` and `k + 2`.
        let columns = here
            .windows(3)
            .zip(above.iter().skip(1).zip(below.iter().skip(1)));
        for (h, (&a, &b)) in columns {
            let gx = 0.5 * (f64::from(h[2]) - f64::from(h[0]));
            let gy = 0.5 * (f64::from(b) - f64::from(a));
            xx += gx * gx;
            xy += gx * gy;
            yy += gy * gy;
        }
    }
    Some(Matrix2::new(xx, xy, xy, yy))
}

/// The aperture-aware corner sigma (module doc) of `e`, fitted with rms residual `residual_px`
/// (per coordinate) to tracks that landed at `pts` in `curr` (normalised), windows of
/// `window` px; none when fewer than three tracks have a window or the fit is not determined.
pub(super) fn corner_sigma_px(
    curr: &GrayImage,
    e: &Estimate,
    pts: &Vector<Point2f>,
    window: i32,
    residual_px: f64,
) -> Option<f64> {
    let (w, h) = (curr.width, curr.height);
    let c = ((f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0);
    let inverse = crate::prior::Prior {
        a: e.a,
        b_px: e.b_px,
    }
    .inverse()?;
    let mut info = Matrix6::<f64>::zeros();
    let mut n = 0;
    for q in pts.iter() {
        let Some(g) = structure_tensor(curr, q.x, q.y, window) else {
            continue;
        };
        let strongest = g.symmetric_eigenvalues().max();
        if !(strongest > 0.0 && strongest.is_finite()) {
            continue;
        }
        // Where the track started (the fit's coordinates are `prev`'s).
        let (u, v) = inverse.apply(f64::from(q.x) - c.0, f64::from(q.y) - c.1);
        let j = jacobian(u, v);
        info += j.transpose() * (g / strongest) * j;
        n += 1;
    }
    if n < 3 {
        return None;
    }
    let cov = info.try_inverse()?;
    let (wf, hf) = (f64::from(w) - 1.0, f64::from(h) - 1.0);
    let worst = [(0.0, 0.0), (wf, 0.0), (0.0, hf), (wf, hf)]
        .iter()
        .map(|&(x, y)| {
            let j = jacobian(x - c.0, y - c.1);
            (j * cov * j.transpose()).symmetric_eigenvalues().max()
        })
        .fold(0.0, f64::max);
    let sigma = residual_px * worst.max(0.0).sqrt();
    sigma.is_finite().then_some(sigma)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(f: impl Fn(f64, f64) -> f64) -> GrayImage {
        let n = 64u32;
        let data = (0..n * n)
            .map(|k| f(f64::from(k % n), f64::from(k / n)).clamp(0.0, 255.0) as u8)
            .collect();
        GrayImage {
            width: n,
            height: n,
            data,
        }
    }

    fn estimate() -> Estimate {
        super::super::bare_estimate(&crate::prior::Prior::IDENTITY)
    }

    fn grid() -> Vector<Point2f> {
        (0..5)
            .flat_map(|i| {
                (0..5).map(move |j| Point2f::new(12.0 + 10.0 * i as f32, 12.0 + 10.0 * j as f32))
            })
            .collect()
    }

    /// Round windows give the round fit's sigma; windows of one orientation a larger one.
    #[test]
    fn streaks_of_one_way_predict_a_worse_fit_than_round_texture() {
        let round = image(|x, y| 128.0 + 60.0 * (0.7 * x).sin() * (0.7 * y).sin());
        let streaks = image(|x, y| 128.0 + 60.0 * (0.7 * x + 0.05 * y).sin());
        let pts = grid();
        let s_round = corner_sigma_px(&round, &estimate(), &pts, 9, 0.1).unwrap();
        let s_streaks = corner_sigma_px(&streaks, &estimate(), &pts, 9, 0.1).unwrap();
        // The round fit over the same 25 points: residual sqrt((1 + leverage) / n).
        let at: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (f64::from(p.x), f64::from(p.y)))
            .collect();
        let ols = super::super::fit::corner_sigma_px(&at, 0.1, 64, 64);
        assert!(
            s_round >= 0.99 * ols && s_round < 1.25 * ols,
            "{s_round} {ols}"
        );
        assert!(s_streaks > 5.0 * s_round, "{s_streaks} {s_round}");
    }
}
