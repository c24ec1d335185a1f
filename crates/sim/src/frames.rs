//! Vision in the loop, the simulator's side: each camera frame it renders what the vision layer
//! asks for ([`crate::sensors::vision`]), turns the layer's report into the controller's
//! measurements (the target's pixel into a bearing, an obstacle's region into `p_o` and `w_o`
//! by ofcore's [`ofcore::obstacle_flow`]), assigns the obstacles to the controller's slots, and
//! logs each frame against the truth ([`VisionRow`]).
//!
//! Obstacle slots: offrame's [`ObstacleSlots`] (a new obstacle takes the first slot never used,
//! one seen again under a new id takes back its slot within [`SAME_OBSTACLE_RAD`]); past the
//! slots, an obstacle is counted and ignored. The measurements of a frame hold until the next
//! frame.

use crate::camera::CameraParams;
use crate::render::Renderer;
use crate::scenario::{Scenario, CAPACITY};
use crate::sensors::vision::{
    FrameReport, FrameRequest, FrameSource, FrameVision, Source, TargetReport,
};
use crate::sensors::{FlowSensorMode, TargetSighting};
use crate::vehicle::{VehicleState, V3};
use nalgebra::UnitQuaternion;
use ofcore::obstacle_avoidance::ObstacleMeasurement;
use ofcore::obstacle_flow::obstacle_from_region;
use ofcore::Attitude;
pub use offrame::slots::{ObstacleSlots, SAME_OBSTACLE_RAD};
use ofio::{GrayImage, View};
use serde::{Deserialize, Serialize};

/// A detection within this angle of a true obstacle's disc (its angular radius plus this) is a
/// true one, rad (5 deg): for the log and the summary only.
const TRUE_DETECTION_MARGIN_RAD: f64 = 0.0873;

/// One frame of vision in the loop, against the truth.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VisionRow {
    /// Time, s.
    pub t_s: f64,
    /// The flow estimate's quality (0: refused; none: no pair or flow not from the frames).
    pub flow_quality: Option<u8>,
    /// Tracks that survived the forward-backward check.
    pub flow_tracked: Option<u32>,
    /// Inliers of the fit.
    pub flow_inliers: Option<u32>,
    /// The fit's rms residual, px.
    pub flow_residual_px: Option<f64>,
    /// Time of the estimate, ms.
    pub flow_ms: Option<f64>,
    /// Why the estimate was refused.
    pub flow_failure: Option<String>,
    /// The target's confidence, when found.
    pub target_confidence: Option<f64>,
    /// The target's pixel error against its true projection, px, when found.
    pub target_error_px: Option<f64>,
    /// The target's bearing error, rad, when found.
    pub target_error_rad: Option<f64>,
    /// Why the target was not found.
    pub target_miss: Option<String>,
    /// The height from the pad's apparent size ([`ofcore::marker_height`], with the true
    /// attitude), m, when found.
    pub pad_height_m: Option<f64>,
    /// Its error against the camera's true height, m.
    pub pad_height_error_m: Option<f64>,
    /// Obstacles found.
    pub obstacles: Option<u32>,
    /// Of which within the disc of a true obstacle.
    pub true_obstacles: Option<u32>,
    /// The distance to the nearest true obstacle's centre, m.
    pub nearest_obstacle_m: Option<f64>,
    /// Time finding the target and the obstacles, ms.
    pub detect_ms: f64,
    /// The camera's exposure gain on the frame (1: the scenario's own exposure; steps from
    /// [`crate::faults::Faults::exposure_step_rate`]).
    pub exposure_gain: f64,
}

/// The CSV columns of the vision log.
pub const VISION_COLUMNS: [&str; 19] = [
    "t_s",
    "flow_quality",
    "flow_tracked",
    "flow_inliers",
    "flow_residual_px",
    "flow_ms",
    "flow_failure",
    "target_confidence",
    "target_error_px",
    "target_error_rad",
    "target_miss",
    "pad_height_m",
    "pad_height_error_m",
    "obstacles",
    "true_obstacles",
    "nearest_obstacle_m",
    "detect_ms",
    "frame",
    "exposure_gain",
];

impl VisionRow {
    /// Its cells, in [`VISION_COLUMNS`]' order (`frame` is its index).
    pub fn cells(&self, frame: usize) -> Vec<String> {
        fn o<T: std::fmt::Display>(x: &Option<T>) -> String {
            x.as_ref().map_or_else(String::new, |v| v.to_string())
        }
        vec![
            self.t_s.to_string(),
            o(&self.flow_quality),
            o(&self.flow_tracked),
            o(&self.flow_inliers),
            o(&self.flow_residual_px),
            o(&self.flow_ms),
            o(&self.flow_failure),
            o(&self.target_confidence),
            o(&self.target_error_px),
            o(&self.target_error_rad),
            o(&self.target_miss),
            o(&self.pad_height_m),
            o(&self.pad_height_error_m),
            o(&self.obstacles),
            o(&self.true_obstacles),
            o(&self.nearest_obstacle_m),
            self.detect_ms.to_string(),
            frame.to_string(),
            self.exposure_gain.to_string(),
        ]
    }
}

/// Vision in the loop's counts, in the summary.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct VisionSummary {
    /// Frames measured.
    pub frames: u64,
    /// Flow estimates refused.
    pub flow_failures: u64,
    /// Frames the target was looked for in, and found in.
    pub target_frames: u64,
    /// See [`VisionSummary::target_frames`].
    pub target_found: u64,
    /// The target's bearing error, median and 99th percentile, rad.
    pub target_error_median_rad: Option<f64>,
    /// See [`VisionSummary::target_error_median_rad`].
    pub target_error_p99_rad: Option<f64>,
    /// The height from the pad's apparent size against the true height: the median and 99th
    /// percentile of `|h_pad / h - 1|` over the frames the pad was found in.
    pub pad_height_error_median_rel: Option<f64>,
    /// See [`VisionSummary::pad_height_error_median_rel`].
    pub pad_height_error_p99_rel: Option<f64>,
    /// Obstacle detections (frames times obstacles), and of them outside every true
    /// obstacle's disc.
    pub obstacle_detections: u64,
    /// See [`VisionSummary::obstacle_detections`].
    pub false_obstacle_detections: u64,
    /// Detections past the controller's slots (ignored).
    pub unassigned_obstacle_detections: u64,
    /// The distance to the nearest true obstacle at the first true detection, m.
    pub first_obstacle_detection_m: Option<f64>,
}

/// The vision layer, the renderer, and what the flight keeps of them.
pub(crate) struct Frames<'a> {
    pub(crate) renderer: Renderer,
    vision: &'a mut dyn FrameVision,
    camera: CameraParams,
    want: (bool, bool, bool),
    /// The step of the last frame measured.
    last_k: Option<usize>,
    slots: ObstacleSlots,
    /// The obstacle measurements of the last frame (held until the next).
    pub(crate) obstacles: [Option<ObstacleMeasurement>; CAPACITY],
    pub(crate) summary: VisionSummary,
    target_errors: Vec<f64>,
    /// `|h_pad / h - 1|` of each frame the pad was found in.
    pad_height_errors: Vec<f64>,
    pub(crate) rows: Vec<VisionRow>,
}

/// What one frame gave the flight.
pub(crate) struct FrameOut {
    /// `A|b`, quality, interval (when the flow is from the frames and a pair was measured).
    pub(crate) flow: Option<(ofcore::affine_flow::AffineDisplacement, u8, f64)>,
    /// The target (when sensed from the frames): the sighting or none.
    pub(crate) target: Option<Option<TargetSighting>>,
}

/// The renderer at one pose, as the vision layer's frame source.
struct At<'r> {
    renderer: &'r mut Renderer,
    q: UnitQuaternion<f64>,
    pos: V3,
}

impl FrameSource for At<'_> {
    fn section(&mut self) -> GrayImage {
        self.renderer.render(&self.q, &self.pos)
    }
    fn view(&mut self, view: &View) -> Option<GrayImage> {
        self.renderer.render_view(&self.q, &self.pos, view).ok()
    }
}

impl<'a> Frames<'a> {
    pub(crate) fn new(sc: &Scenario, renderer: Renderer, vision: &'a mut dyn FrameVision) -> Self {
        Self {
            renderer,
            vision,
            camera: sc.camera,
            want: (
                matches!(sc.flow, FlowSensorMode::Vision { .. }),
                sc.sensing.target == Source::Vision,
                sc.sensing.obstacles == Source::Vision,
            ),
            last_k: None,
            slots: ObstacleSlots::new(sc.obstacles.len().min(CAPACITY)),
            obstacles: [None; CAPACITY],
            summary: VisionSummary::default(),
            target_errors: Vec::new(),
            pad_height_errors: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// The frame at step `k` (`dt_s` a step), the rates `omega` averaged since the last frame.
    pub(crate) fn frame(
        &mut self,
        k: usize,
        dt_s: f64,
        state: &VehicleState,
        omega: V3,
        truth: &Truth,
    ) -> FrameOut {
        let interval_s = self.last_k.map_or(0.0, |k0| dt_s * (k - k0) as f64);
        let request = FrameRequest {
            t_s: dt_s * k as f64,
            flow: self.want.0,
            target: self.want.1,
            obstacles: self.want.2,
            interval_s,
            omega_body_rad_s: [omega.x, omega.y, omega.z],
            f_px: self.camera.f_px,
            image_px: (self.camera.width_px, self.camera.height_px),
            lens: self.camera.lens.filter(|_| self.camera.distorts()),
        };
        let mut source = At {
            renderer: &mut self.renderer,
            q: state.q_body_to_ned,
            pos: state.pos_ned_m,
        };
        let report = self.vision.frame(&request, &mut source);
        let had_pair = self.last_k.is_some();
        self.last_k = Some(k);
        self.summary.frames += 1;
        let mut row = VisionRow {
            t_s: k as f64 * dt_s,
            detect_ms: report.detect_ms,
            exposure_gain: f64::from(self.renderer.exposure_gain()),
            ..VisionRow::default()
        };
        let flow = self.flow(&report, had_pair, interval_s, &mut row);
        let target = self
            .want
            .1
            .then(|| self.target(&report, state, truth, &mut row));
        if self.want.2 {
            self.obstacles_of(&report, state, omega, interval_s, truth, &mut row);
        }
        self.rows.push(row);
        FrameOut { flow, target }
    }

    fn flow(
        &mut self,
        report: &FrameReport,
        had_pair: bool,
        interval_s: f64,
        row: &mut VisionRow,
    ) -> Option<(ofcore::affine_flow::AffineDisplacement, u8, f64)> {
        if !(self.want.0 && had_pair) {
            return None;
        }
        if let Some(s) = &report.flow_stats {
            row.flow_tracked = Some(s.tracked);
            row.flow_inliers = Some(s.inliers);
            row.flow_residual_px = s.residual_px;
            row.flow_ms = Some(s.ms);
            row.flow_failure.clone_from(&s.failure);
        }
        let (d, q) = match report.flow {
            Some(f) => (f.displacement, f.quality),
            None => {
                self.summary.flow_failures += 1;
                (ofcore::affine_flow::AffineDisplacement::identity(), 0)
            }
        };
        row.flow_quality = Some(q);
        Some((d, q, interval_s))
    }

    fn target(
        &mut self,
        report: &FrameReport,
        state: &VehicleState,
        truth: &Truth,
        row: &mut VisionRow,
    ) -> Option<TargetSighting> {
        self.summary.target_frames += 1;
        row.target_miss.clone_from(&report.target_miss);
        let t = report.target?;
        row.target_confidence = Some(t.confidence);
        // The ideal pinhole's pixel (the vision layer undistorts through a lens).
        let f = self.camera.f_px;
        let bearing = V3::new(t.pixel.0, t.pixel.1, f).normalize();
        let p = state
            .q_body_to_ned
            .inverse_transform_vector(&(truth.target_ned_m - state.pos_ned_m));
        if p.z > 0.0 {
            let (u, v) = (f * p.x / p.z, f * p.y / p.z);
            row.target_error_px = Some(((u - t.pixel.0).powi(2) + (v - t.pixel.1).powi(2)).sqrt());
            let err = bearing.dot(&p.normalize()).clamp(-1.0, 1.0).acos();
            row.target_error_rad = Some(err);
            self.target_errors.push(err);
        }
        self.pad_height(&t, &bearing, state, row);
        if t.confidence < truth.min_target_confidence {
            row.target_miss = Some(format!(
                "confidence {:.2} under {:.2}",
                t.confidence, truth.min_target_confidence
            ));
            return None;
        }
        self.summary.target_found += 1;
        Some(TargetSighting {
            bearing_body: bearing,
            pixel: t.pixel,
            px_per_m: Some(t.px_per_m),
        })
    }

    fn obstacles_of(
        &mut self,
        report: &FrameReport,
        state: &VehicleState,
        omega: V3,
        interval_s: f64,
        truth: &Truth,
        row: &mut VisionRow,
    ) {
        let q = state.q_body_to_ned.quaternion();
        let att = Attitude::from_wxyz([q.w as f32, q.i as f32, q.j as f32, q.k as f32])
            .unwrap_or_default();
        self.obstacles = [None; CAPACITY];
        let nearest = truth
            .obstacles
            .iter()
            .map(|(c, _)| (c - state.pos_ned_m).norm())
            .fold(f64::INFINITY, f64::min);
        row.nearest_obstacle_m = nearest.is_finite().then_some(nearest);
        let (mut seen, mut real) = (0u32, 0u32);
        for o in &report.obstacles {
            let Ok(m) = obstacle_from_region(
                &o.region,
                interval_s as f32,
                &omega.cast::<f32>(),
                &att,
                self.camera.f_px as f32,
            ) else {
                continue;
            };
            seen += 1;
            let dir_ned = state.q_body_to_ned * m.bearing_body.cast::<f64>();
            if truth.is_true_detection(&state.pos_ned_m, &dir_ned) {
                real += 1;
                if self.summary.first_obstacle_detection_m.is_none() {
                    self.summary.first_obstacle_detection_m = Some(nearest);
                }
            }
            match self.slots.slot_of(o.id, &dir_ned) {
                Some(slot) => {
                    if let Some(s) = self.obstacles.get_mut(slot) {
                        *s = Some(m);
                    }
                }
                None => self.summary.unassigned_obstacle_detections += 1,
            }
        }
        self.summary.obstacle_detections += u64::from(seen);
        self.summary.false_obstacle_detections += u64::from(seen - real);
        row.obstacles = Some(seen);
        row.true_obstacles = Some(real);
    }

    /// The height from the pad's scale, with the true attitude, against the true height.
    fn pad_height(
        &mut self,
        t: &TargetReport,
        bearing: &V3,
        state: &VehicleState,
        row: &mut VisionRow,
    ) {
        let q = state.q_body_to_ned.quaternion();
        let Ok(att) = Attitude::from_wxyz([q.w as f32, q.i as f32, q.j as f32, q.k as f32]) else {
            return;
        };
        let h = ofcore::marker_height::height_from_marker_scale(
            t.px_per_m as f32,
            self.camera.f_px as f32,
            &bearing.cast::<f32>(),
            &att,
        );
        let (Some(h), true_h) = (h.map(f64::from), state.height_m()) else {
            return;
        };
        row.pad_height_m = Some(h);
        row.pad_height_error_m = Some(h - true_h);
        if true_h > 0.0 {
            self.pad_height_errors.push((h / true_h - 1.0).abs());
        }
    }

    /// The summary's counts, with the target's error percentiles.
    pub(crate) fn finish(&mut self) -> VisionSummary {
        let (median, p99) = percentiles(std::mem::take(&mut self.target_errors));
        self.summary.target_error_median_rad = median;
        self.summary.target_error_p99_rad = p99;
        let (median, p99) = percentiles(std::mem::take(&mut self.pad_height_errors));
        self.summary.pad_height_error_median_rel = median;
        self.summary.pad_height_error_p99_rel = p99;
        self.summary.clone()
    }
}

/// The median and the 99th percentile of `e` (none when empty).
fn percentiles(mut e: Vec<f64>) -> (Option<f64>, Option<f64>) {
    e.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        (!e.is_empty()).then(|| {
            let i = ((e.len() - 1) as f64 * p).round() as usize;
            e.get(i).copied().unwrap_or(f64::NAN)
        })
    };
    (pct(0.5), pct(0.99))
}

/// The truth the frames are judged against.
pub(crate) struct Truth {
    pub(crate) target_ned_m: V3,
    /// The obstacles: centre (NED, m) and radius (m).
    pub(crate) obstacles: Vec<(V3, f64)>,
    pub(crate) min_target_confidence: f64,
}

impl Truth {
    /// True when direction `dir_ned` from `pos` points within a true obstacle's disc plus the
    /// margin.
    fn is_true_detection(&self, pos: &V3, dir_ned: &V3) -> bool {
        self.obstacles.iter().any(|(c, r)| {
            let to = c - pos;
            let d = to.norm();
            let disc = (r / d.max(*r)).asin();
            let off = dir_ned.normalize().dot(&(to / d)).clamp(-1.0, 1.0).acos();
            off <= disc + TRUE_DETECTION_MARGIN_RAD
        })
    }
}
