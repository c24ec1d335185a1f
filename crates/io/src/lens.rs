//! A real camera's lens: OpenCV's intrinsics `fx, fy, cx, cy` and its two distortion models,
//! in pure Rust, so that the renderer, the estimators and the recorded-frame format share one
//! definition (checked against OpenCV's own `projectPoints`, `undistortPoints` and their
//! fisheye versions in ofvision's tests).
//!
//! A point `(X, Y, Z)` in the camera frame (`Z` along the optical axis) has normalised
//! coordinates `x = X / Z`, `y = Y / Z`; the lens moves them to `(x_d, y_d)`
//! ([`Distortion::distort`]) and the sensor puts them at pixel `u = fx x_d + cx`,
//! `v = fy y_d + cy` (OpenCV's convention: the centre of pixel column `c` at `u = c`).
//!
//! * Radial-tangential (OpenCV's default model, ROS's `plumb_bob`, Kalibr's `radtan`), with
//!   `r^2 = x^2 + y^2` and `k = 1 + k1 r^2 + k2 r^4 + k3 r^6`:
//!   `x_d = x k + 2 p1 x y + p2 (r^2 + 2 x^2)`, `y_d = y k + p1 (r^2 + 2 y^2) + 2 p2 x y`.
//! * Fisheye (OpenCV's `cv::fisheye`, ROS's and Kalibr's `equidistant`), with `r` as above,
//!   `theta = atan r` and `theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4
//!   theta^8)`: `x_d = (theta_d / r) x`, `y_d = (theta_d / r) y`.
//!
//! Undistortion ([`Distortion::undistort`]) inverts the model by Newton's method to 1e-12 in
//! normalised coordinates (OpenCV's `undistortPoints` stops after 5 fixed-point iterations by
//! default, which leaves tenths of a pixel at the corners of a strongly distorted lens). A lens
//! is only invertible where its model does not fold over (`k1 = -0.3` folds at `r = 1.05`):
//! [`Lens::validate`] checks that the whole image lies inside that region, and undistorting a
//! point outside it is `None`, never a wrong point.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A lens's distortion, in normalised coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Distortion {
    /// None: a pinhole.
    #[default]
    None,
    /// OpenCV's radial-tangential model (`plumb_bob`, `radtan`); coefficients not given are 0.
    #[serde(alias = "plumb_bob", alias = "radial-tangential")]
    Radtan {
        /// Radial, `r^2`.
        #[serde(default)]
        k1: f64,
        /// Radial, `r^4`.
        #[serde(default)]
        k2: f64,
        /// Tangential.
        #[serde(default)]
        p1: f64,
        /// Tangential.
        #[serde(default)]
        p2: f64,
        /// Radial, `r^6`.
        #[serde(default)]
        k3: f64,
    },
    /// OpenCV's fisheye model (`equidistant`); coefficients not given are 0.
    #[serde(alias = "equidistant")]
    Fisheye {
        /// `theta^3`.
        #[serde(default)]
        k1: f64,
        /// `theta^5`.
        #[serde(default)]
        k2: f64,
        /// `theta^7`.
        #[serde(default)]
        k3: f64,
        /// `theta^9`.
        #[serde(default)]
        k4: f64,
    },
}

/// Newton's tolerance on the distorted point, normalised units.
const TOLERANCE: f64 = 1e-12;
/// Newton's iterations, at most (it converges in 3 to 6 where the model is invertible).
const MAX_ITERATIONS: usize = 50;

impl Distortion {
    /// The coefficients in OpenCV's order (`k1 k2 p1 p2 k3`, or `k1 k2 k3 k4` for the fisheye).
    pub fn coefficients(&self) -> Vec<f64> {
        match *self {
            Self::None => Vec::new(),
            Self::Radtan { k1, k2, p1, p2, k3 } => vec![k1, k2, p1, p2, k3],
            Self::Fisheye { k1, k2, k3, k4 } => vec![k1, k2, k3, k4],
        }
    }

    /// True when it moves no point.
    pub fn is_none(&self) -> bool {
        self.coefficients().iter().all(|c| *c == 0.0)
    }

    /// The distorted normalised point of the normalised point `(x, y)`.
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        match *self {
            Self::None => (x, y),
            Self::Radtan { k1, k2, p1, p2, k3 } => {
                let r2 = x * x + y * y;
                let k = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                (
                    x * k + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                    y * k + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
                )
            }
            Self::Fisheye { .. } => {
                let r = (x * x + y * y).sqrt();
                if r < 1e-15 {
                    return (x, y);
                }
                let s = self.fisheye_theta_d(r.atan()) / r;
                (s * x, s * y)
            }
        }
    }

    /// The normalised point whose distortion is `(xd, yd)`, when the model is invertible there.
    pub fn undistort(&self, xd: f64, yd: f64) -> Option<(f64, f64)> {
        if !(xd.is_finite() && yd.is_finite()) {
            return None;
        }
        match *self {
            Self::None => Some((xd, yd)),
            Self::Radtan { .. } => self.undistort_radtan(xd, yd),
            Self::Fisheye { .. } => self.undistort_fisheye(xd, yd),
        }
    }

    /// `theta_d` of the fisheye model.
    fn fisheye_theta_d(&self, theta: f64) -> f64 {
        let Self::Fisheye { k1, k2, k3, k4 } = *self else {
            return theta;
        };
        let t2 = theta * theta;
        theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    }

    /// The Jacobian of the radial-tangential model at `(x, y)`, row-major.
    fn radtan_jacobian(&self, x: f64, y: f64) -> [[f64; 2]; 2] {
        let Self::Radtan { k1, k2, p1, p2, k3 } = *self else {
            return [[1.0, 0.0], [0.0, 1.0]];
        };
        let r2 = x * x + y * y;
        let k = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // dk/dr2
        let dk = k1 + r2 * (2.0 * k2 + 3.0 * r2 * k3);
        [
            [
                k + 2.0 * x * x * dk + 2.0 * p1 * y + 6.0 * p2 * x,
                2.0 * x * y * dk + 2.0 * p1 * x + 2.0 * p2 * y,
            ],
            [
                2.0 * x * y * dk + 2.0 * p1 * x + 2.0 * p2 * y,
                k + 2.0 * y * y * dk + 6.0 * p1 * y + 2.0 * p2 * x,
            ],
        ]
    }

    fn undistort_radtan(&self, xd: f64, yd: f64) -> Option<(f64, f64)> {
        let (mut x, mut y) = (xd, yd);
        for _ in 0..MAX_ITERATIONS {
            let (fx, fy) = self.distort(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex * ex + ey * ey < TOLERANCE * TOLERANCE {
                return self.unfolded(x, y).then_some((x, y));
            }
            let j = self.radtan_jacobian(x, y);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det.is_nan() || det <= 1e-9 {
                return None;
            }
            x -= (j[1][1] * ex - j[0][1] * ey) / det;
            y -= (j[0][0] * ey - j[1][0] * ex) / det;
            if !(x.is_finite() && y.is_finite()) {
                return None;
            }
        }
        None
    }

    fn undistort_fisheye(&self, xd: f64, yd: f64) -> Option<(f64, f64)> {
        let theta_d = (xd * xd + yd * yd).sqrt();
        if theta_d < 1e-15 {
            return Some((xd, yd));
        }
        let Self::Fisheye { k1, k2, k3, k4 } = *self else {
            return None;
        };
        let mut theta = theta_d;
        for _ in 0..MAX_ITERATIONS {
            let e = self.fisheye_theta_d(theta) - theta_d;
            let slope = |t: f64| {
                let t2 = t * t;
                1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
            };
            if e.abs() < TOLERANCE {
                // Monotonic from the centre to here, and in front of the camera.
                let inside = (0.0..std::f64::consts::FRAC_PI_2).contains(&theta)
                    && (1..=8).all(|i| slope(theta * f64::from(i) / 8.0) > 0.0);
                let s = theta.tan() / theta_d;
                return inside.then_some((s * xd, s * yd));
            }
            let d = slope(theta);
            if d.is_nan() || d <= 1e-9 {
                return None;
            }
            theta -= e / d;
            if !theta.is_finite() {
                return None;
            }
        }
        None
    }

    /// True where the radial-tangential model does not fold over: its Jacobian's determinant
    /// is positive there and along the way from the centre (a fold shows as a sign change).
    fn unfolded(&self, x: f64, y: f64) -> bool {
        (1..=8).all(|i| {
            let s = f64::from(i) / 8.0;
            let j = self.radtan_jacobian(s * x, s * y);
            j[0][0] * j[1][1] - j[0][1] * j[1][0] > 0.0
        })
    }
}

/// A camera's intrinsics and distortion, OpenCV's convention (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lens {
    /// Focal length along the image x axis, px.
    pub fx_px: f64,
    /// Focal length along the image y axis, px.
    pub fy_px: f64,
    /// Principal point x, px (the centre of pixel column `c` at `c`).
    pub cx_px: f64,
    /// Principal point y, px.
    pub cy_px: f64,
    /// The distortion.
    #[serde(default)]
    pub distortion: Distortion,
}

/// What is wrong with a lens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LensError {
    /// A focal length is not a positive finite number.
    FocalLength,
    /// The principal point is not finite.
    PrincipalPoint,
    /// A distortion coefficient is not finite.
    Coefficient,
    /// The model folds over (cannot be inverted) inside the image: at this pixel.
    FoldsOver {
        /// The pixel, px.
        at_px: (f64, f64),
    },
}

impl fmt::Display for LensError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::FocalLength => f.write_str("fx_px and fy_px must be positive finite numbers"),
            Self::PrincipalPoint => f.write_str("cx_px and cy_px must be finite"),
            Self::Coefficient => f.write_str("distortion coefficients must be finite"),
            Self::FoldsOver { at_px } => write!(
                f,
                "the distortion cannot be inverted inside the image (at pixel ({:.1}, {:.1})): \
                 the model folds over there",
                at_px.0, at_px.1
            ),
        }
    }
}

impl std::error::Error for LensError {}

impl Lens {
    /// A pinhole of focal length `f_px` centred on a `width x height` image.
    pub fn pinhole(f_px: f64, width_px: u32, height_px: u32) -> Self {
        Self {
            fx_px: f_px,
            fy_px: f_px,
            cx_px: (f64::from(width_px) - 1.0) / 2.0,
            cy_px: (f64::from(height_px) - 1.0) / 2.0,
            distortion: Distortion::None,
        }
    }

    /// The pixel of the normalised (undistorted) point `(x, y)`.
    pub fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let (xd, yd) = self.distortion.distort(x, y);
        (self.fx_px * xd + self.cx_px, self.fy_px * yd + self.cy_px)
    }

    /// The normalised (undistorted) point seen at pixel `(u, v)`, where the model is
    /// invertible.
    pub fn normalised(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        self.distortion
            .undistort((u - self.cx_px) / self.fx_px, (v - self.cy_px) / self.fy_px)
    }

    /// The ideal pinhole's pixel (focal `f_ideal_px`, from the optical axis) of the sensor
    /// pixel `(u, v)` counted from the centre of a `width x height` image (`u = x - (width -
    /// 1) / 2` for OpenCV's `x`), where the model is invertible.
    pub fn ideal_from_centred(
        &self,
        (u, v): (f64, f64),
        (width_px, height_px): (u32, u32),
        f_ideal_px: f64,
    ) -> Option<(f64, f64)> {
        let (cx, cy) = (
            (f64::from(width_px) - 1.0) / 2.0,
            (f64::from(height_px) - 1.0) / 2.0,
        );
        let (x, y) = self.normalised(u + cx, v + cy)?;
        Some((f_ideal_px * x, f_ideal_px * y))
    }

    /// Check the numbers, and that the model can be inverted over a `width x height` image
    /// (its border and diagonals sampled every 8 px, each point undistorted and distorted
    /// back to within 1e-6 px).
    pub fn validate(&self, width_px: u32, height_px: u32) -> Result<(), LensError> {
        let pos = |x: f64| x > 0.0 && x.is_finite();
        if !(pos(self.fx_px) && pos(self.fy_px)) {
            return Err(LensError::FocalLength);
        }
        if !(self.cx_px.is_finite() && self.cy_px.is_finite()) {
            return Err(LensError::PrincipalPoint);
        }
        if !self.distortion.coefficients().iter().all(|c| c.is_finite()) {
            return Err(LensError::Coefficient);
        }
        let (w, h) = (f64::from(width_px) - 1.0, f64::from(height_px) - 1.0);
        let n = (width_px.max(height_px) / 8).max(2);
        for i in 0..=n {
            let s = f64::from(i) / f64::from(n);
            let samples = [
                (s * w, 0.0),
                (s * w, h),
                (0.0, s * h),
                (w, s * h),
                (s * w, s * h),
                (s * w, (1.0 - s) * h),
            ];
            for (u, v) in samples {
                let back = self.normalised(u, v).map(|(x, y)| self.pixel(x, y));
                if !back.is_some_and(|(bu, bv)| (bu - u).hypot(bv - v) < 1e-6) {
                    return Err(LensError::FoldsOver { at_px: (u, v) });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn radtan() -> Distortion {
        Distortion::Radtan {
            k1: -0.3,
            k2: 0.08,
            p1: 1e-3,
            p2: -5e-4,
            k3: 0.0,
        }
    }

    #[test]
    fn undistort_inverts_distort() {
        let fisheye = Distortion::Fisheye {
            k1: -0.02,
            k2: 0.005,
            k3: 0.0,
            k4: 0.0,
        };
        for d in [radtan(), fisheye, Distortion::None] {
            for (x, y) in [(0.0, 0.0), (0.3, -0.2), (-0.7, 0.5), (0.01, 0.9)] {
                let (xd, yd) = d.distort(x, y);
                let (bx, by) = d.undistort(xd, yd).unwrap();
                assert!(
                    (bx - x).abs() < 1e-11 && (by - y).abs() < 1e-11,
                    "{d:?} {x} {y}"
                );
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let d = radtan();
        let (x, y, h) = (0.4, -0.3, 1e-6);
        let j = d.radtan_jacobian(x, y);
        let (ax, ay) = d.distort(x + h, y);
        let (bx, by) = d.distort(x - h, y);
        let (cx, cy) = d.distort(x, y + h);
        let (ex, ey) = d.distort(x, y - h);
        let num = [
            [(ax - bx) / (2.0 * h), (cx - ex) / (2.0 * h)],
            [(ay - by) / (2.0 * h), (cy - ey) / (2.0 * h)],
        ];
        for r in 0..2 {
            for c in 0..2 {
                assert!((j[r][c] - num[r][c]).abs() < 1e-8, "{j:?} {num:?}");
            }
        }
    }

    #[test]
    fn a_lens_that_folds_over_inside_the_image_is_refused() {
        // k1 = -0.3 folds at r = 1.05: a 900 px image at f = 300 reaches r = 2.1 at its corners.
        let mut lens = Lens::pinhole(300.0, 900, 900);
        lens.distortion = Distortion::Radtan {
            k1: -0.3,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        };
        assert!(matches!(
            lens.validate(900, 900),
            Err(LensError::FoldsOver { .. })
        ));
        // Its pixels reach at most r_d = 0.70 (at r = 1.05): a 250 px image (r_d up to 0.59
        // at its corners) is invertible, a 320 px one (0.75) is not.
        let mut small = Lens::pinhole(300.0, 250, 250);
        small.distortion = lens.distortion;
        small.validate(250, 250).unwrap();
        let mut larger = Lens::pinhole(300.0, 320, 320);
        larger.distortion = lens.distortion;
        assert!(larger.validate(320, 320).is_err());
        // Outside the invertible region, undistortion says so.
        assert_eq!(lens.distortion.undistort(1.0, 1.0), None);
        let bad = Lens {
            fx_px: f64::NAN,
            ..small
        };
        assert_eq!(bad.validate(250, 250), Err(LensError::FocalLength));
    }

    #[test]
    fn lenses_read_from_toml_with_their_model_names() {
        #[derive(Deserialize)]
        struct T {
            lens: Lens,
        }
        let t: T = toml::from_str(
            "[lens]\nfx_px = 300.0\nfy_px = 301.0\ncx_px = 99.5\ncy_px = 99.5\n\
             distortion = { model = \"plumb_bob\", k1 = -0.3 }\n",
        )
        .unwrap();
        assert_eq!(
            t.lens.distortion.coefficients(),
            vec![-0.3, 0.0, 0.0, 0.0, 0.0]
        );
        let bad = toml::from_str::<T>(
            "[lens]\nfx_px = 300.0\nfy_px = 301.0\ncx_px = 99.5\ncy_px = 99.5\n\
             distortion = { model = \"radtan\", q1 = -0.3 }\n",
        );
        assert!(bad.is_err());
    }
}
