//! The estimators in a real camera: tracked points undistorted, not the image.
//!
//! The paper's `A|b` (eq (24)) is the displacement of a pinhole image. A real lens bends it: a
//! pure translation moves the corners of a barrel-distorted section less than its centre, and
//! an affine fit to those tracks is biased. A [`SectionLens`] maps a section's pixels (OpenCV
//! coordinates, the centre of pixel `(c, r)` at `(c, r)`) to the *ideal section*: the same
//! section seen by a pinhole of focal length `f_ideal_px` on the optical axis,
//! `x_i = f_ideal x_n + (w - 1) / 2` with `x_n` the undistorted normalised coordinate
//! ([`ofio::Lens::normalised`]). The estimators track in the image as it is and fit `A|b`
//! between the undistorted tracks, so that their estimates are the pinhole's, in centred
//! coordinates about the optical axis, as eq (28) wants them. Without distortion, with
//! `fx = fy = f_ideal` and the section centred on the principal point, the map is the identity.
//!
//! The dense `ecc` has no tracks: it aligns the sections undistorted into the ideal section
//! ([`SectionLens::ideal_maps`], OpenCV's `remap`), the only way one affine warp can hold a
//! pinhole's motion; its check's tracks are undistorted as above.

use crate::GrayImage;
use ofio::{Lens, View};
use serde::Serialize;

/// A real camera's whole image, and the ideal pinhole its measurements are expressed in: for
/// detectors that work in views of the image ([`ofio::View`]: sensor pixels from the image
/// centre), such as the obstacle detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImageLens {
    /// The camera's lens.
    pub lens: Lens,
    /// The image's width and height, px.
    pub image_px: (u32, u32),
    /// The ideal pinhole's focal length, px.
    pub f_ideal_px: f64,
}

impl ImageLens {
    /// The ideal pinhole's pixel (from the optical axis) of sensor pixel `(u, v)` (from the
    /// image centre), where the lens is invertible.
    pub fn ideal(&self, u: f64, v: f64) -> Option<(f64, f64)> {
        self.lens
            .ideal_from_centred((u, v), self.image_px, self.f_ideal_px)
    }

    /// The sensor pixel (from the image centre) of the ideal pinhole's pixel `(x, y)`.
    pub fn sensor(&self, x: f64, y: f64) -> (f64, f64) {
        let (px, py) = self.lens.pixel(x / self.f_ideal_px, y / self.f_ideal_px);
        (
            px - (f64::from(self.image_px.0) - 1.0) / 2.0,
            py - (f64::from(self.image_px.1) - 1.0) / 2.0,
        )
    }
}

impl ImageLens {
    /// `image` (showing `view`, sensor pixels) resampled into the ideal pinhole: the view that
    /// covers what it shows at the sensor view's pitch (at most twice its pixels a side), and the image there (bilinear; black where
    /// the sensor view does not reach). For detectors whose geometry needs straight lines (a
    /// marker's edges); none when the view cannot be undistorted.
    pub fn rectified(&self, image: &GrayImage, view: &View) -> Option<(GrayImage, View)> {
        let (w, h) = (f64::from(view.width), f64::from(view.height));
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for i in 0..=16 {
            let s = f64::from(i) / 16.0;
            for (x, y) in [(s * w, 0.0), (s * w, h), (0.0, s * h), (w, s * h)] {
                let (u, v) = (view.u0 + x * view.step, view.v0 + y * view.step);
                let (a, b) = self.ideal(u, v)?;
                lo = (lo.0.min(a), lo.1.min(b));
                hi = (hi.0.max(a), hi.1.max(b));
            }
        }
        // The sensor view's pitch, at most twice its pixels a side.
        let step = view
            .step
            .max((hi.0 - lo.0) / (2.0 * w))
            .max((hi.1 - lo.1) / (2.0 * h));
        if !(step > 0.0 && step.is_finite()) {
            return None;
        }
        let ideal = View {
            u0: lo.0,
            v0: lo.1,
            step,
            width: ((hi.0 - lo.0) / step).ceil() as u32,
            height: ((hi.1 - lo.1) / step).ceil() as u32,
        };
        let n = ideal.width as usize * ideal.height as usize;
        let (mut mx, mut my) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for r in 0..ideal.height {
            for c in 0..ideal.width {
                let (x, y) = ideal.to_camera(f64::from(c), f64::from(r));
                let (u, v) = self.sensor(x, y);
                mx.push(((u - view.u0) / view.step - 0.5) as f32);
                my.push(((v - view.v0) / view.step - 0.5) as f32);
            }
        }
        let out = remap(image, (ideal.width, ideal.height), &mx, &my).ok()?;
        Some((out, ideal))
    }
}

/// `image` sampled at `(mx, my)` (OpenCV's `remap`, bilinear, black outside) into an image
/// of `size`, the maps' size.
fn remap(image: &GrayImage, size: (u32, u32), mx: &[f32], my: &[f32]) -> opencv::Result<GrayImage> {
    use opencv::core::{Mat, Scalar, BORDER_CONSTANT};
    use opencv::prelude::*;
    let (w, h) = (image.width as i32, image.height as i32);
    let src = Mat::new_rows_cols_with_data(h, w, &image.data)?;
    let (mw, mh) = (size.0 as i32, size.1 as i32);
    let (mx, my) = (
        Mat::new_rows_cols_with_data(mh, mw, mx)?,
        Mat::new_rows_cols_with_data(mh, mw, my)?,
    );
    let mut out = Mat::default();
    opencv::imgproc::remap(
        &src,
        &mut out,
        &mx,
        &my,
        opencv::imgproc::INTER_LINEAR,
        BORDER_CONSTANT,
        Scalar::all(0.0),
    )?;
    Ok(GrayImage {
        width: size.0,
        height: size.1,
        data: out.data_bytes()?.to_vec(),
    })
}

/// A section of a real camera's image, and the ideal pinhole its estimates are expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SectionLens {
    /// The camera's lens.
    pub lens: Lens,
    /// The image pixel of the section's pixel `(0, 0)`, px.
    pub origin_px: (f64, f64),
    /// The section's width and height, px.
    pub section_px: (u32, u32),
    /// The ideal pinhole's focal length, px (the controller's `f`).
    pub f_ideal_px: f64,
}

impl SectionLens {
    /// `Ok` when its numbers can map a point: positive finite focal lengths (the lens's and
    /// the ideal one), a finite principal point, origin and distortion; the first that is not,
    /// otherwise. (Whether the model folds over is [`ofio::Lens::validate`]'s, over the whole
    /// image, when the camera is read.) The estimators check it on every estimate: through a
    /// NaN or a zero focal length every track was dropped and the error blamed the tracking.
    pub fn check(&self) -> Result<(), crate::param_range::BadParameter> {
        use crate::param_range::require;
        let l = &self.lens;
        let focal = [
            ("lens.fx_px", l.fx_px),
            ("lens.fy_px", l.fy_px),
            ("lens.f_ideal_px", self.f_ideal_px),
        ];
        for (name, f) in focal {
            require(f > 0.0 && f.is_finite(), name, f, "positive and finite")?;
        }
        let place = [l.cx_px, l.cy_px, self.origin_px.0, self.origin_px.1];
        let places = place.map(|x| ("lens.principal_point_and_origin", x));
        let coefficients = l.distortion.coefficients().into_iter();
        let coefficients = coefficients.map(|x| ("lens.distortion", x));
        for (name, x) in places.into_iter().chain(coefficients) {
            require(x.is_finite(), name, x, "finite")?;
        }
        Ok(())
    }

    /// The section's centre in its own OpenCV coordinates.
    fn centre(&self) -> (f64, f64) {
        (
            (f64::from(self.section_px.0) - 1.0) / 2.0,
            (f64::from(self.section_px.1) - 1.0) / 2.0,
        )
    }

    /// The ideal-section point of section pixel `(x, y)`, where the lens is invertible.
    pub fn to_ideal(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let (xn, yn) = self
            .lens
            .normalised(x + self.origin_px.0, y + self.origin_px.1)?;
        let c = self.centre();
        Some((self.f_ideal_px * xn + c.0, self.f_ideal_px * yn + c.1))
    }

    /// The section pixel of the ideal-section point `(x, y)`.
    pub fn from_ideal(&self, x: f64, y: f64) -> (f64, f64) {
        let c = self.centre();
        let (u, v) = self
            .lens
            .pixel((x - c.0) / self.f_ideal_px, (y - c.1) / self.f_ideal_px);
        (u - self.origin_px.0, v - self.origin_px.1)
    }

    /// For every pixel of the ideal section (row-major), the section pixel it is seen at: the
    /// maps of OpenCV's `remap` that undistort the section (for the dense `ecc`).
    pub fn ideal_maps(&self) -> (Vec<f32>, Vec<f32>) {
        let (w, h) = self.section_px;
        let n = w as usize * h as usize;
        let (mut mx, mut my) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for r in 0..h {
            for c in 0..w {
                let (x, y) = self.from_ideal(f64::from(c), f64::from(r));
                mx.push(x as f32);
                my.push(y as f32);
            }
        }
        (mx, my)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ofio::Distortion;

    fn barrel() -> SectionLens {
        let mut lens = Lens::pinhole(300.0, 250, 250);
        lens.distortion = Distortion::Radtan {
            k1: -0.3,
            k2: 0.0,
            p1: 1e-3,
            p2: 0.0,
            k3: 0.0,
        };
        SectionLens {
            lens,
            origin_px: (25.0, 25.0),
            section_px: (200, 200),
            f_ideal_px: 300.0,
        }
    }

    #[test]
    fn a_pinhole_on_the_axis_is_the_identity() {
        let s = SectionLens {
            lens: Lens::pinhole(300.0, 900, 900),
            origin_px: (350.0, 350.0),
            section_px: (200, 200),
            f_ideal_px: 300.0,
        };
        for (x, y) in [(0.0, 0.0), (199.0, 17.5), (99.5, 99.5)] {
            let (u, v) = s.to_ideal(x, y).unwrap();
            assert!((u - x).abs() < 1e-12 && (v - y).abs() < 1e-12);
        }
    }

    #[test]
    fn ideal_and_section_points_round_trip() {
        let s = barrel();
        for (x, y) in [(0.0, 0.0), (199.0, 3.0), (57.0, 140.0)] {
            let (u, v) = s.to_ideal(x, y).unwrap();
            let (bx, by) = s.from_ideal(u, v);
            assert!((bx - x).abs() < 1e-9 && (by - y).abs() < 1e-9);
        }
        // Barrel distortion: the section's corner is farther out in the ideal section.
        let (u, _) = s.to_ideal(0.0, 0.0).unwrap();
        assert!(u < -3.0, "{u}");
    }

    #[test]
    fn the_undistorting_maps_send_each_ideal_pixel_to_where_it_is_seen() {
        let s = barrel();
        let (mx, my) = s.ideal_maps();
        assert_eq!(mx.len(), 200 * 200);
        // The ideal section's corner is seen inside the section (barrel distortion).
        assert!(mx[0] > 0.0 && my[0] > 0.0);
        let i = 57 * 200 + 140;
        let (x, y) = s.to_ideal(f64::from(mx[i]), f64::from(my[i])).unwrap();
        assert!(
            (x - 140.0).abs() < 1e-3 && (y - 57.0).abs() < 1e-3,
            "{x} {y}"
        );
    }
}
