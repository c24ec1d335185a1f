//! Recorded sequences from a scenario: the camera's section rendered along the scenario's
//! flight, with the ground truth of every frame pair, in ofvision's recorded-frame format.

use nalgebra::UnitQuaternion;
use ofsim::render::{obstacle_spheres, true_affine, LandingPad, Renderer, Texture};
use ofsim::scenario::Scenario;
use ofvision::recorded::{Camera, FrameRow, RecordedError, SequenceWriter};
use std::fmt;
use std::path::Path;

/// The most frames a recording takes (100 000: over an hour at 25 Hz).
pub const MAX_FRAMES: usize = 100_000;

/// What to record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recording {
    /// The first frame's time, s.
    pub start_s: f64,
    /// Frames, 1 to [`MAX_FRAMES`].
    pub frames: usize,
    /// Sensor noise, gray levels (0-255), 1 sigma.
    pub pixel_noise: f64,
}

/// Why a recording could not be made.
#[derive(Debug)]
pub enum RecordError {
    /// A setting out of range.
    Invalid(&'static str),
    /// The flight ends before the frames asked for.
    TooShort {
        /// Frames the flight gives after `start_s`.
        available: usize,
    },
    /// The flight could not be flown (its reason).
    Flight(String),
    /// A file could not be written.
    Write(RecordedError),
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Invalid(r) => f.write_str(r),
            Self::TooShort { available } => {
                write!(
                    f,
                    "the flight gives only {available} frames after the start time"
                )
            }
            Self::Flight(why) => write!(f, "cannot fly the scenario to record: {why}"),
            Self::Write(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for RecordError {}

impl Recording {
    fn check(&self) -> Result<(), RecordError> {
        if !(self.start_s >= 0.0 && self.start_s.is_finite()) {
            return Err(RecordError::Invalid(
                "the start time must be a non-negative finite number",
            ));
        }
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(RecordError::Invalid("frames must be 1 to 100000"));
        }
        if !ofsim::sensors::flow::pixel_noise_ok(self.pixel_noise) {
            return Err(RecordError::Invalid(
                "the pixel noise must be 0 to 255 gray levels (1 sigma)",
            ));
        }
        Ok(())
    }
}

/// Render `rec.frames` frames of `sc`'s flight from `rec.start_s` into the folder `dir` (which
/// the caller stages: the folder is complete only when this returns). A scenario that measures
/// something from frames is flown with vision in the loop ([`crate::in_loop::fly`], its own
/// estimator), as `ofvision fly` flies it; any other by the simulator alone.
pub fn record(sc: &Scenario, rec: &Recording, dir: &Path) -> Result<(), RecordError> {
    rec.check()?;
    let mut sc = sc.clone();
    let frame_dt = 1.0 / sc.camera.rate_hz;
    sc.sim.log_every_s = frame_dt;
    sc.sim.stop_when_target_leaves_view = false;
    let rows = flown_rows(&sc)?;
    let picked: Vec<_> = rows
        .iter()
        .filter(|r| r.t_s + 1e-9 >= rec.start_s)
        .take(rec.frames)
        .collect();
    if picked.len() < rec.frames {
        return Err(RecordError::TooShort {
            available: picked.len(),
        });
    }
    let mut frames = Vec::with_capacity(picked.len());
    let mut prev: Option<UnitQuaternion<f64>> = None;
    for r in picked {
        let q = UnitQuaternion::from_euler_angles(r.rpy_rad.x, r.rpy_rad.y, r.rpy_rad.z);
        // The body rate over the interval from the previous frame (what a gyro integrated
        // between frames gives, and what eq (28) derotates with); the first frame has none.
        let omega = match prev {
            Some(q0) => (q0.inverse() * q).scaled_axis() / frame_dt,
            None => r.omega_body_rad_s,
        };
        frames.push((frame_row(r.t_s, &omega, &q, &r.pos_ned_m), q, r.pos_ned_m));
        prev = Some(q);
    }
    write_sequence(&sc, rec.pixel_noise, frames, dir).map_err(RecordError::Write)
}

/// The log rows of `sc`'s flight, with vision in the loop when it needs it; a flight the
/// simulator refuses is an error with its reason.
fn flown_rows(sc: &Scenario) -> Result<Vec<ofsim::log::LogRow>, RecordError> {
    let mut rows = Vec::new();
    let summary = if sc.needs_vision() {
        crate::in_loop::fly(sc, None, Some(&mut rows), None)
            .map_err(|e| RecordError::Flight(e.to_string()))?
            .0
    } else {
        ofsim::sim::run(sc, Some(&mut rows))
    };
    match summary.refusal() {
        Some(why) => Err(RecordError::Flight(why.to_string())),
        None => Ok(rows),
    }
}

/// Render each `(row, attitude, position)` of `frames` with `sc`'s camera, ground texture,
/// landing pad (when it has one), obstacles and seed, on the exact render path, into the
/// recorded-frame folder `dir` (which the caller stages), each row given the true `A|b` from the
/// previous frame (the writer [`record`] and the ULog replay share).
pub fn write_sequence(
    sc: &Scenario,
    pixel_noise: f64,
    frames: impl IntoIterator<Item = (FrameRow, UnitQuaternion<f64>, nalgebra::Vector3<f64>)>,
    dir: &Path,
) -> Result<(), RecordedError> {
    let cam = sc.camera;
    let mut renderer = Renderer::new(
        cam,
        Texture::procedural(sc.seed),
        obstacle_spheres(&sc.obstacles),
        pixel_noise,
        sc.seed,
    )
    .with_pad(LandingPad::new(
        sc.pad(),
        nalgebra::Vector3::from(sc.target.position_ned_m),
    ));
    let camera = Camera {
        f_px: cam.f_px,
        width_px: cam.section_px,
        height_px: cam.section_px,
        cx_px: None,
        cy_px: None,
        section_px: cam.section_px,
        video: None,
        // The frames are the section: the lens's principal point moves with its origin.
        lens: cam.lens.filter(|_| cam.distorts()).map(|l| {
            let origin = |side: u32| f64::from(side - cam.section_px) / 2.0;
            ofio::Lens {
                cx_px: l.cx_px - origin(cam.width_px),
                cy_px: l.cy_px - origin(cam.height_px),
                ..l
            }
        }),
        calibration: None,
    };
    let mut w = SequenceWriter::create(dir, &camera)?;
    let mut prev: Option<(UnitQuaternion<f64>, nalgebra::Vector3<f64>)> = None;
    for (mut row, q, pos) in frames {
        let img = renderer.render(&q, &pos);
        if let Some((a, b)) = prev.map(|(q0, p0)| true_affine(&cam, &q0, &p0, &q, &pos)) {
            (row.a11, row.a12, row.a21, row.a22) =
                (Some(a[0][0]), Some(a[0][1]), Some(a[1][0]), Some(a[1][1]));
            (row.bx_px, row.by_px) = (Some(b[0]), Some(b[1]));
        }
        w.push(&img, row)?;
        prev = Some((q, pos));
    }
    w.finish()
}

fn frame_row(
    t_s: f64,
    omega: &nalgebra::Vector3<f64>,
    q: &UnitQuaternion<f64>,
    pos: &nalgebra::Vector3<f64>,
) -> FrameRow {
    let qq = q.quaternion();
    FrameRow {
        frame: 0,
        t_s,
        p_rad_s: Some(omega.x),
        q_rad_s: Some(omega.y),
        r_rad_s: Some(omega.z),
        qw: Some(qq.w),
        qx: Some(qq.i),
        qy: Some(qq.j),
        qz: Some(qq.k),
        height_m: Some(-pos.z),
        a11: None,
        a12: None,
        a21: None,
        a22: None,
        bx_px: None,
        by_px: None,
        x_ned_m: Some(pos.x),
        y_ned_m: Some(pos.y),
        z_ned_m: Some(pos.z),
    }
}
