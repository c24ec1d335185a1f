//! The camera's view, rendered in pure Rust: a textured ground plane with the landing pad
//! ([`pad`]) on it and textured spheres for obstacles, seen from a pose through the pinhole
//! camera of [`crate::camera::CameraParams`].
//!
//! A frame is a [`View`] of the image: the central section the flow is estimated on
//! ([`Renderer::render`]), or any window at any binning ([`Renderer::render_view`]: the
//! region a detector asks for, the whole image binned for a search), the pixels a camera would
//! deliver there, cropped and binned. Pixel `(col, row)` of a view has camera coordinates
//! `u = u0 + (col + 0.5) step`, `v = v0 + (row + 0.5) step` from the principal point, image
//! x along body x and image y along body y (ofcore's convention).
//!
//! Two paths ([`RenderMode`]):
//! * [`RenderMode::Exact`] (module `exact`): the ground points under every pixel's corners
//!   computed exactly, the texture sampled trilinearly at the footprint they span in each of
//!   its layers. The reference, and the renderer's only path before the atlas.
//! * [`RenderMode::Atlas`] (module `atlas`, the simulator's default): the ground prefiltered
//!   in cached tiles of power-of-two spacing, two bilinear fetches a pixel, a fast noise
//!   generator. `cargo bench -p ofsim --bench sim -- render` times both on the same frames.
//!
//! Anti-aliasing, both paths: each pixel sees the ground filtered over its own footprint, so
//! that frames taken at altitude, where a pixel covers several texels, do not alias.
//!
//! Noise: one key a frame from the renderer's seeded stream (the section's frames and the
//! other views' frames from two streams, so that asking for a view never changes a section);
//! one generator per row under that key, so a frame is the same whatever the number of
//! threads.
//!
//! Through a real lens ([`crate::camera::CameraParams::lens`]) a view is the pinhole view
//! that covers it, resampled through the lens, the noise added after (module `lens`).
//!
//! Ground truth for a frame pair is [`true_affine`]: the plane-induced homography between the two
//! poses, fitted by least squares with an affine map over the section's pixel grid (GUIDE
//! section 3).

mod atlas;
mod exact;
mod lens;
mod noise;
pub mod pad;
mod scene;
mod texture;
mod truth;

pub use atlas::Atlas;
pub use ofio::{GrayImage, View};
pub use pad::{LandingPad, PadKind};
pub use scene::{obstacle_spheres, Sphere};
pub use texture::{Texture, TextureError};
pub use truth::true_affine;

use crate::camera::{CameraParams, MAX_IMAGE_SIDE_PX};
use crate::rng::{rng, Stream};
use crate::vehicle::V3;
use nalgebra::UnitQuaternion;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use scene::Scene;
use serde::{Deserialize, Serialize};

/// Views whose maps through the lens are kept (the section, the obstacles' whole image, the
/// target's window, and one more).
const LENS_MAPS: usize = 4;

/// How frames are rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderMode {
    /// Cached prefiltered ground tiles, two bilinear fetches a pixel (the default).
    #[default]
    Atlas,
    /// Every pixel's footprint traced and the texture sampled in every layer: the reference.
    Exact,
}

/// A view the renderer cannot draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewError(pub View);

impl std::fmt::Display for ViewError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cannot render a view {} x {} px at step {} from ({}, {}): sides must be 1 to \
             {MAX_IMAGE_SIDE_PX} px, the step and origin finite and the step positive",
            self.0.width, self.0.height, self.0.step, self.0.u0, self.0.v0
        )
    }
}

impl std::error::Error for ViewError {}

/// An exposure gain the renderer cannot apply: not a finite positive number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExposureError(pub f32);

impl std::fmt::Display for ExposureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "exposure gain {} is not a finite positive number",
            self.0
        )
    }
}

impl std::error::Error for ExposureError {}

/// Renders the camera's frames.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: CameraParams,
    scene: Scene,
    noise_sigma: f64,
    /// The exposure's gain on the scene's brightness, before the noise and the 8-bit
    /// quantisation (1: the scenario's own exposure).
    exposure_gain: f32,
    mode: RenderMode,
    /// The section's frame keys.
    rng: ChaCha8Rng,
    /// The other views' frame keys.
    view_rng: ChaCha8Rng,
    atlas: Atlas,
    /// The last views' maps through the lens ([`lens`]), when the camera has one, the most
    /// recent last.
    lens_maps: Vec<lens::LensMap>,
}

impl Renderer {
    /// A renderer of the exact path ([`RenderMode::Exact`]; [`Renderer::with_mode`] changes it);
    /// `noise_sigma` is the sensor's white noise in gray levels (0-255), seeded.
    pub fn new(
        camera: CameraParams,
        texture: Texture,
        spheres: Vec<Sphere>,
        noise_sigma: f64,
        seed: u64,
    ) -> Self {
        let mut r = rng(seed, Stream::Render);
        r.set_word_pos(1 << 40); // away from the texture's draws
        let mut view_rng = rng(seed, Stream::Render);
        view_rng.set_word_pos(1 << 41);
        Self {
            camera,
            scene: Scene {
                texture,
                pad: None,
                spheres,
            },
            noise_sigma,
            exposure_gain: 1.0,
            mode: RenderMode::Exact,
            rng: r,
            view_rng,
            atlas: Atlas::default(),
            lens_maps: Vec::new(),
        }
    }

    /// With this render path.
    pub fn with_mode(mut self, mode: RenderMode) -> Self {
        self.mode = mode;
        self
    }

    /// With a landing pad on the ground.
    pub fn with_pad(mut self, pad: Option<LandingPad>) -> Self {
        self.scene.pad = pad;
        self
    }

    /// From the next frame on, the scene's brightness times `gain` before the noise is added
    /// and the frame quantised to 8 bits (what clips at 255 stays clipped): an exposure step.
    /// A gain of 1 renders what the renderer rendered before, bit for bit.
    pub fn set_exposure_gain(&mut self, gain: f32) -> Result<(), ExposureError> {
        if !(gain.is_finite() && gain > 0.0) {
            return Err(ExposureError(gain));
        }
        self.exposure_gain = gain;
        Ok(())
    }

    /// The exposure gain ([`Renderer::set_exposure_gain`]).
    pub fn exposure_gain(&self) -> f32 {
        self.exposure_gain
    }

    /// The render path.
    pub fn mode(&self) -> RenderMode {
        self.mode
    }

    /// The atlas (its statistics).
    pub fn atlas(&self) -> &Atlas {
        &self.atlas
    }

    /// Render the section seen from attitude `q_body_to_ned` at `pos_ned_m`.
    pub fn render(&mut self, q_body_to_ned: &UnitQuaternion<f64>, pos_ned_m: &V3) -> GrayImage {
        let view = View::centred(self.camera.section_px);
        let key: [u8; 32] = self.rng.random();
        self.draw(q_body_to_ned, pos_ned_m, &view, key)
    }

    /// Render `view` (any window of the image at any binning) seen from attitude
    /// `q_body_to_ned` at `pos_ned_m`; its noise from the views' own stream.
    pub fn render_view(
        &mut self,
        q_body_to_ned: &UnitQuaternion<f64>,
        pos_ned_m: &V3,
        view: &View,
    ) -> Result<GrayImage, ViewError> {
        let ok_side = |s: u32| (1..=MAX_IMAGE_SIDE_PX).contains(&s);
        let finite = view.u0.is_finite() && view.v0.is_finite() && view.step.is_finite();
        if !(ok_side(view.width) && ok_side(view.height) && finite && view.step > 0.0) {
            return Err(ViewError(*view));
        }
        let key: [u8; 32] = self.view_rng.random();
        Ok(self.draw(q_body_to_ned, pos_ned_m, view, key))
    }

    fn draw(&mut self, q: &UnitQuaternion<f64>, pos: &V3, view: &View, key: [u8; 32]) -> GrayImage {
        if !self.camera.distorts() {
            let sensor = (self.noise_sigma, self.exposure_gain);
            return self.draw_pinhole(q, pos, view, key, sensor);
        }
        let map = match self.lens_maps.iter().position(|m| m.is_for(view)) {
            Some(i) => Some(self.lens_maps.remove(i)),
            None => lens::LensMap::new(&self.camera, view),
        };
        let Some(map) = map else {
            // No pixel of the view can be undistorted: nothing is seen.
            return GrayImage::new(view.width, view.height);
        };
        // The scene through the lens at the scenario's exposure, then the sensor: the exposure's
        // gain, the noise and the clipping after the lens, as a real sensor clips what the lens
        // brought it.
        let pinhole = self.draw_pinhole(q, pos, &map.pinhole, key, (0.0, 1.0));
        let mut k = [0u8; 8];
        k.copy_from_slice(&key[8..16]);
        let sensor = (self.noise_sigma, self.exposure_gain);
        let img = map.sample(&pinhole, sensor, u64::from_le_bytes(k));
        if self.lens_maps.len() >= LENS_MAPS {
            self.lens_maps.remove(0);
        }
        self.lens_maps.push(map);
        img
    }

    /// `view` through the ideal pinhole, seen by a sensor of `(noise_sigma, exposure_gain)`
    /// (gray levels of noise, the gain on the brightness).
    fn draw_pinhole(
        &mut self,
        q: &UnitQuaternion<f64>,
        pos: &V3,
        view: &View,
        key: [u8; 32],
        (noise_sigma, exposure_gain): (f64, f32),
    ) -> GrayImage {
        let r = q.to_rotation_matrix().into_inner();
        match self.mode {
            RenderMode::Exact => exact::ExactPath {
                scene: &self.scene,
                f_px: self.camera.f_px,
                noise_sigma,
                exposure_gain,
                view,
            }
            .render(&r, pos, key),
            RenderMode::Atlas => {
                let mut k = [0u8; 8];
                k.copy_from_slice(&key[..8]);
                atlas::AtlasPath {
                    scene: &self.scene,
                    f_px: self.camera.f_px,
                    noise_sigma,
                    exposure_gain,
                    view,
                }
                .render(&mut self.atlas, &r, pos, u64::from_le_bytes(k))
            }
        }
    }
}
