//! Frames through a real lens ([`crate::camera::CameraParams::lens`]): each sensor pixel of
//! the view sees the ideal pinhole's point it undistorts to ([`CameraParams::ideal_px`]); the
//! pinhole view that covers those points is rendered without noise by the frame's own path,
//! sampled bilinearly at them, and the sensor's noise added per sensor pixel, as a camera adds
//! it after its optics. This is how camera simulators apply a calibrated distortion (a remap of
//! an ideal render); the pinhole render's anti-aliasing carries over, slightly softened by the
//! resampling (averaging 2 x 2 samples of a render twice finer cost three times the time and
//! did not improve the pad's bearing in `vision_lens`).
//!
//! The map from a view's pixels to the ideal pinhole is kept for the last few views drawn
//! (the section and the obstacles' whole image come back every frame), so that undistortion
//! costs once per view, not per frame.

use super::noise::{gray_level, FastNoise};
use crate::camera::{CameraParams, MAX_IMAGE_SIDE_PX};
use ofio::{GrayImage, View};

/// Where each pixel of a view looks in the ideal pinhole, and the pinhole view that covers it.
#[derive(Debug, Clone)]
pub(super) struct LensMap {
    /// The sensor view.
    view: View,
    /// The pinhole view to render.
    pub(super) pinhole: View,
    /// For each sensor pixel (row-major), its bilinear fetch in `pinhole`, or none outside the
    /// lens's invertible region.
    at: Vec<Option<Fetch>>,
}

/// A bilinear fetch: the index of the top-left pixel of the four, and the weights of the
/// right column and the bottom row.
#[derive(Debug, Clone, Copy)]
struct Fetch {
    index: usize,
    fx: f32,
    fy: f32,
}

/// Pinhole pixels of margin around the points a view samples (for the bilinear fetch).
const MARGIN_PX: f64 = 2.0;

impl LensMap {
    /// The map of `view` through `camera`'s lens, if its pinhole view can be drawn.
    pub(super) fn new(camera: &CameraParams, view: &View) -> Option<Self> {
        let (w, h) = (view.width as usize, view.height as usize);
        let mut ideal = Vec::with_capacity(w * h);
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for row in 0..h {
            for col in 0..w {
                let (u, v) = view.to_camera(col as f64, row as f64);
                let p = camera.ideal_px(u, v);
                if let Some((x, y)) = p {
                    lo = (lo.0.min(x), lo.1.min(y));
                    hi = (hi.0.max(x), hi.1.max(y));
                }
                ideal.push(p);
            }
        }
        if !(lo.0.is_finite() && hi.0.is_finite()) {
            return None;
        }
        let step = view.step;
        let m = MARGIN_PX * step;
        let side = |a: f64, b: f64| ((b - a + 2.0 * m) / step).ceil() as u64 + 1;
        let (pw, ph) = (side(lo.0, hi.0), side(lo.1, hi.1));
        let max = u64::from(MAX_IMAGE_SIDE_PX);
        if pw > max || ph > max {
            return None;
        }
        let pinhole = View {
            u0: lo.0 - m,
            v0: lo.1 - m,
            step,
            width: pw as u32,
            height: ph as u32,
        };
        let fetch = |(x, y): (f64, f64)| {
            let (x, y) = ((x - pinhole.u0) / step - 0.5, (y - pinhole.v0) / step - 0.5);
            // Inside by the margin: the four pixels exist.
            let (c, r) = (x.floor().max(0.0), y.floor().max(0.0));
            Fetch {
                index: r as usize * pw as usize + c as usize,
                fx: (x - c).clamp(0.0, 1.0) as f32,
                fy: (y - r).clamp(0.0, 1.0) as f32,
            }
        };
        let at = ideal.into_iter().map(|p| p.map(fetch)).collect();
        Some(Self {
            view: *view,
            pinhole,
            at,
        })
    }

    /// Whether this is the map of `view`.
    pub(super) fn is_for(&self, view: &View) -> bool {
        self.view == *view
    }

    /// The sensor's frame from the noiseless pinhole frame: its brightness times
    /// `exposure_gain`, with `noise_sigma` gray levels of noise drawn per row under
    /// `noise_key`.
    pub(super) fn sample(
        &self,
        pinhole: &GrayImage,
        (noise_sigma, exposure_gain): (f64, f32),
        noise_key: u64,
    ) -> GrayImage {
        let w = self.view.width as usize;
        let mut img = GrayImage::new(self.view.width, self.view.height);
        for (row, (out, at)) in img
            .data
            .chunks_mut(w.max(1))
            .zip(self.at.chunks(w.max(1)))
            .enumerate()
        {
            let mut noise = FastNoise::new(noise_key, row as u64);
            for (o, p) in out.iter_mut().zip(at) {
                let value = p.map_or(0.0, |f| bilinear(pinhole, f));
                *o = gray_level(value / 255.0 * exposure_gain, noise_sigma * noise.next());
            }
        }
        img
    }
}

/// `img`'s bilinear fetch `f`, gray levels (0 where a pixel is missing).
fn bilinear(img: &GrayImage, f: Fetch) -> f32 {
    let w = img.width as usize;
    let at = |i: usize| img.data.get(i).map_or(0.0, |v| f32::from(*v));
    let top = at(f.index) * (1.0 - f.fx) + at(f.index + 1) * f.fx;
    let bottom = at(f.index + w) * (1.0 - f.fx) + at(f.index + w + 1) * f.fx;
    top * (1.0 - f.fy) + bottom * f.fy
}
