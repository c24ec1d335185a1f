//! The camera: a pinhole at the centre of mass on the body axes, looking along `+z_b`; image x
//! along body x, image y along body y (ofcore's convention).
//!
//! With a `lens` ([`ofio::Lens`]: `fx, fy, cx, cy` and OpenCV's distortion), the frames are
//! what that real camera delivers: the renderer draws through it, the true-geometry target
//! sensor projects through it, and the estimators undistort their tracks into the ideal pinhole
//! of focal length `f_px` that the controller and the ground truth use. Sensor coordinates
//! (what a [`ofio::View`] and a detection's pixel are in) are then px from the image centre,
//! `u = x - (width - 1) / 2` for OpenCV's pixel `x`; without a lens the image centre is the
//! principal point, as before.

use crate::vehicle::V3;
use ofio::{Lens, LensError};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The largest image side, px (16384: larger frames are refused before anything is
/// allocated; ofio's limit for images too).
pub const MAX_IMAGE_SIDE_PX: u32 = ofio::image::MAX_IMAGE_SIDE_PX;

/// The largest section the renderer draws and an estimator reads, px (1024: five times the
/// paper's 200, one million pixels a frame).
pub const MAX_SECTION_PX: u32 = 1024;

/// The pinhole camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraParams {
    /// Focal length, px. Ours: 300 px (the paper does not give its camera). With the image below
    /// it sees 56.3 deg off-axis along x and y, 64.7 deg along the diagonals: the paper's start
    /// `[20; 20; -20]` puts the target 54.7 deg off the vertical, and accelerating towards it
    /// tilts the camera away by up to 6 deg, so a narrower lens loses the target at once.
    pub f_px: f64,
    /// Image width, px. Ours: 900.
    pub width_px: u32,
    /// Image height, px. Ours: 900.
    pub height_px: u32,
    /// Side of the central section the flow is estimated on, px. Paper: 200.
    pub section_px: u32,
    /// Frame rate, Hz. Ours: 25 (the paper does not give it).
    pub rate_hz: f64,
    /// A real lens the frames are seen through (none: the pinhole of `f_px`). Its `fx_px`,
    /// `fy_px`, `cx_px`, `cy_px` in OpenCV's convention, its distortion OpenCV's
    /// radial-tangential or fisheye model; from a calibration (`ofvision calibration` prints
    /// one as TOML).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lens: Option<Lens>,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            f_px: 300.0,
            width_px: 900,
            height_px: 900,
            section_px: 200,
            rate_hz: 25.0,
            lens: None,
        }
    }
}

/// What is wrong with a camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraError {
    /// `f_px` is outside [`ofio::image::FOCAL_LENGTH_RANGE_PX`] (1 to 1e6 px).
    FocalLength,
    /// A side is 0 or above [`MAX_IMAGE_SIDE_PX`].
    ImageSize,
    /// The section is 0, above [`MAX_SECTION_PX`], or larger than the image.
    SectionSize,
    /// `rate_hz` is not a positive finite number.
    Rate,
    /// The lens is impossible or cannot be inverted over the image.
    Lens(LensError),
}

impl CameraError {
    /// The key, as in a scenario's `[camera]` table.
    pub fn key(&self) -> &'static str {
        match self {
            Self::FocalLength => "f_px",
            Self::ImageSize => "width_px",
            Self::SectionSize => "section_px",
            Self::Rate => "rate_hz",
            Self::Lens(_) => "lens",
        }
    }
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::FocalLength => f.write_str("f_px must be 1 to 1e6 px"),
            Self::ImageSize => write!(f, "image sides must be 1 to {MAX_IMAGE_SIDE_PX} px"),
            Self::SectionSize => write!(
                f,
                "section_px must be 1 to {MAX_SECTION_PX} px and fit in the image"
            ),
            Self::Rate => f.write_str("rate_hz must be a positive finite number"),
            Self::Lens(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for CameraError {}

impl CameraParams {
    /// Half field of view along x and y, rad.
    pub fn half_fov_rad(&self) -> (f64, f64) {
        (
            (0.5 * f64::from(self.width_px) / self.f_px).atan(),
            (0.5 * f64::from(self.height_px) / self.f_px).atan(),
        )
    }

    /// The image centre in OpenCV's pixel coordinates, px.
    fn centre_px(&self) -> (f64, f64) {
        (
            (f64::from(self.width_px) - 1.0) / 2.0,
            (f64::from(self.height_px) - 1.0) / 2.0,
        )
    }

    /// The sensor pixel (from the image centre; through the lens when there is one) of a
    /// body-frame direction, if it is in the image.
    pub fn project(&self, p_body: &V3) -> Option<(f64, f64)> {
        if p_body.z.is_nan() || p_body.z <= 1e-9 {
            return None;
        }
        let (u, v) = match &self.lens {
            None => (
                self.f_px * p_body.x / p_body.z,
                self.f_px * p_body.y / p_body.z,
            ),
            Some(l) => {
                let (px, py) = l.pixel(p_body.x / p_body.z, p_body.y / p_body.z);
                let c = self.centre_px();
                (px - c.0, py - c.1)
            }
        };
        let inside =
            u.abs() <= 0.5 * f64::from(self.width_px) && v.abs() <= 0.5 * f64::from(self.height_px);
        inside.then_some((u, v))
    }

    /// The ideal pinhole's pixel (focal `f_px`, from the optical axis) of the sensor pixel
    /// `(u, v)` (from the image centre): itself without a lens; undistorted through it, where
    /// it is invertible, with one.
    pub fn ideal_px(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        let Some(l) = &self.lens else {
            return Some((u, v));
        };
        l.ideal_from_centred((u, v), (self.width_px, self.height_px), self.f_px)
    }

    /// The body-frame unit direction seen at sensor pixel `(u, v)` (from the image centre).
    pub fn bearing_of(&self, u: f64, v: f64) -> Option<V3> {
        let (x, y) = self.ideal_px(u, v)?;
        Some(V3::new(x, y, self.f_px).normalize())
    }

    /// Whether frames are seen through a lens other than the ideal pinhole.
    pub fn distorts(&self) -> bool {
        self.lens.is_some_and(|l| {
            let c = self.centre_px();
            let pinhole = Lens::pinhole(self.f_px, self.width_px, self.height_px);
            !(l.distortion.is_none()
                && l.fx_px == pinhole.fx_px
                && l.fy_px == pinhole.fy_px
                && l.cx_px == c.0
                && l.cy_px == c.1)
        })
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), CameraError> {
        let pos = |x: f64| x > 0.0 && x.is_finite();
        if !ofio::image::FOCAL_LENGTH_RANGE_PX.contains(&self.f_px) {
            return Err(CameraError::FocalLength);
        }
        let side = |s: u32| (1..=MAX_IMAGE_SIDE_PX).contains(&s);
        if !(side(self.width_px) && side(self.height_px)) {
            return Err(CameraError::ImageSize);
        }
        if !(1..=MAX_SECTION_PX).contains(&self.section_px)
            || self.section_px > self.width_px.min(self.height_px)
        {
            return Err(CameraError::SectionSize);
        }
        if !pos(self.rate_hz) {
            return Err(CameraError::Rate);
        }
        if let Some(l) = &self.lens {
            l.validate(self.width_px, self.height_px)
                .map_err(CameraError::Lens)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_fov_holds_the_papers_start() {
        let c = CameraParams::default();
        // Level at [20; 20; -20], target at the origin: direction (-1, -1, 1) in the body
        assert!(c.project(&V3::new(-20.0, -20.0, 20.0)).is_some());
        assert!(c.project(&V3::new(-32.0, -32.0, 20.0)).is_none());
        assert!(c.project(&V3::new(0.0, 0.0, -1.0)).is_none());
        let (hx, hy) = c.half_fov_rad();
        assert!((hx.to_degrees() - 56.31).abs() < 0.01 && hx == hy);
    }

    #[test]
    fn impossible_cameras_are_refused() {
        let ok = CameraParams::default();
        let cases = [
            (
                CameraParams {
                    f_px: f64::INFINITY,
                    ..ok
                },
                CameraError::FocalLength,
            ),
            (CameraParams { f_px: 1e300, ..ok }, CameraError::FocalLength),
            (
                CameraParams { f_px: 1e-300, ..ok },
                CameraError::FocalLength,
            ),
            (CameraParams { width_px: 0, ..ok }, CameraError::ImageSize),
            (
                CameraParams {
                    height_px: 4_000_000_000,
                    ..ok
                },
                CameraError::ImageSize,
            ),
            (
                CameraParams {
                    section_px: 901,
                    ..ok
                },
                CameraError::SectionSize,
            ),
            (
                CameraParams {
                    rate_hz: 1e-300 * 0.0,
                    ..ok
                },
                CameraError::Rate,
            ),
        ];
        for (c, e) in cases {
            assert_eq!(c.validate(), Err(e));
        }
    }
}
