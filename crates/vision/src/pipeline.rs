//! The vision pipeline: an estimator, the pad tracker and the obstacle detector as one vision
//! layer ([`offrame::FrameVision`]), with the statistics of their calls. The simulator flies it
//! in the loop (ofloop) and the flight runtime on a real camera's frames: it knows neither.
//!
//! Each frame it asks the frames' owner for the views it needs and no more:
//! * the flow: the central section, estimated against the last one from the gyro prior
//!   ([`crate::prior::GyroPredictor`]: the interval's rotation and the last translation);
//! * the target: the view [`crate::target::PadTracker`] plans (a window of at most 128 px
//!   around the pad, or the whole image while it searches), the pad moved by the rotation the
//!   rates predict;
//! * the obstacles: the whole image binned by [`OBSTACLE_VIEW_STEP`] (300 x 300 px of a
//!   900 x 900 image), fed to [`crate::obstacles::ObstacleDetector`] with the rotation prior.
//!
//! A camera delivers the whole image; the views are what the detectors crop and bin of it. The
//! simulator's renderer draws only them, which is what keeps the simulation fast.

use crate::lens::ImageLens;
use crate::obstacles::{ObstacleDetector, ObstacleParams};
use crate::prior::{GyroPredictor, Prior};
use crate::target::{ImageFrame, PadDetector, PadSpec, PadTracker};
use crate::AffineEstimator;
use offrame::{
    FlowReport, FlowStats, FrameReport, FrameRequest, FrameSource, FrameVision, ObstacleReport,
    TargetReport,
};
use ofio::{GrayImage, View};
use std::time::Instant;

/// The binning of the whole-image view obstacles are found in (3: a 300 x 300 px view of our
/// 900 x 900 image; a 1.5 m sphere 10 m away spans 15 view pixels).
pub const OBSTACLE_VIEW_STEP: f64 = 3.0;

/// The vision layer: the estimator and the detectors, with the statistics of their calls.
pub struct InLoop {
    /// The estimator.
    pub estimator: Box<dyn AffineEstimator>,
    predictor: GyroPredictor,
    prev_section: Option<GrayImage>,
    tracker: Option<PadTracker>,
    last_target_px: Option<(f64, f64)>,
    obstacles: Option<ObstacleDetector>,
    /// The pad detector's fixed corner window, if not its own ([`PadDetector::with_corner_window`]).
    pad_corner_window_px: Option<i32>,
    /// Frames estimated.
    pub frames: u64,
    /// Failed estimates (sent with quality 0, which the controller refuses).
    pub failures: u64,
    /// Time spent estimating, s.
    pub estimate_s: f64,
    /// Time spent finding the target and the obstacles, s (their views' fetching included).
    pub detect_s: f64,
    /// Frames the layer was given.
    pub frames_fetched: u64,
    /// Time spent getting the frames' section and views from their source, s (in the
    /// simulator: rendering them). The views' share is in `detect_s` too; the section's is in
    /// neither `estimate_s` nor `detect_s`.
    pub fetch_s: f64,
    /// The sections measured, with their times (s), when [`InLoop::keeping_frames`].
    pub kept_frames: Option<Vec<(f64, GrayImage)>>,
}

impl InLoop {
    /// The layer with `estimator` for the flow (detectors made as the frames ask for them).
    pub fn new(estimator: Box<dyn AffineEstimator>) -> Self {
        Self {
            estimator,
            predictor: GyroPredictor::default(),
            prev_section: None,
            tracker: None,
            last_target_px: None,
            obstacles: None,
            pad_corner_window_px: None,
            frames: 0,
            failures: 0,
            estimate_s: 0.0,
            detect_s: 0.0,
            frames_fetched: 0,
            fetch_s: 0.0,
            kept_frames: None,
        }
    }

    /// The same layer keeping every section it measures (for an MCAP of the flight).
    pub fn keeping_frames(self) -> Self {
        Self {
            kept_frames: Some(Vec::new()),
            ..self
        }
    }

    /// With the pad detector refining corners over OpenCV's fixed half-window of `px` instead of
    /// its own ([`PadDetector::with_corner_window`]; `None`: its own).
    pub fn with_pad_corner_window(self, px: Option<i32>) -> Self {
        Self {
            pad_corner_window_px: px,
            ..self
        }
    }

    /// Mean time per estimate, ms (0 before any).
    pub fn ms_per_estimate(&self) -> f64 {
        1e3 * self.estimate_s / self.frames.max(1) as f64
    }

    /// Mean time a frame's section and views took to fetch from their source (to render, in
    /// the simulator), ms (0 before any).
    pub fn ms_per_frame_fetched(&self) -> f64 {
        1e3 * self.fetch_s / self.frames_fetched.max(1) as f64
    }

    /// The flow of this frame against the last one.
    fn flow(&mut self, req: &FrameRequest, section: GrayImage, report: &mut FrameReport) {
        if let Some(prev) = self.prev_section.take() {
            let prior = self
                .predictor
                .predict(req.omega_body_rad_s, req.interval_s, req.f_px);
            let t0 = Instant::now();
            let r = self.estimator.estimate_with(&prev, &section, Some(&prior));
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            self.estimate_s += ms / 1e3;
            self.frames += 1;
            self.predictor.observe(r.as_ref().ok());
            report.flow_stats = Some(match &r {
                Ok(e) => FlowStats {
                    tracked: e.tracked,
                    inliers: e.inliers,
                    residual_px: Some(e.residual_px).filter(|x| x.is_finite()),
                    ms,
                    failure: None,
                },
                Err(e) => FlowStats {
                    ms,
                    failure: Some(e.to_string()),
                    ..FlowStats::default()
                },
            });
            match r {
                Ok(e) => {
                    report.flow = Some(FlowReport {
                        displacement: e.displacement(),
                        quality: e.quality,
                    })
                }
                Err(_) => self.failures += 1,
            }
        }
        self.prev_section = Some(section);
    }

    /// The target in the view the tracker plans.
    fn target(
        &mut self,
        req: &FrameRequest,
        source: &mut dyn FrameSource,
        report: &mut FrameReport,
    ) {
        if self.tracker.is_none() {
            let lens = image_lens(req);
            let window = self.pad_corner_window_px;
            self.tracker = PadDetector::new(PadSpec::nested_aruco()).ok().map(|d| {
                let d = d.with_lens(lens).with_corner_window(window);
                let (width_px, height_px) = req.image_px;
                PadTracker::new(
                    d,
                    ImageFrame {
                        width_px,
                        height_px,
                    },
                )
            });
        }
        let Some(tracker) = self.tracker.as_mut() else {
            report.target_miss = Some("the pad detector could not be made".into());
            return;
        };
        let rot = Prior::rotation(req.omega_body_rad_s, req.interval_s, req.f_px);
        let shift = self.last_target_px.map_or((0.0, 0.0), |(u, v)| {
            let (u1, v1) = rot.apply(u, v);
            (u1 - u, v1 - v)
        });
        let view = tracker.plan(shift);
        let Some(image) = source.view(&view) else {
            report.target_miss = Some(format!("the view {view:?} cannot be drawn"));
            return;
        };
        match tracker.update(&image, &view) {
            Ok(d) => {
                self.last_target_px = Some(d.pixel);
                report.target = Some(TargetReport {
                    pixel: d.pixel,
                    confidence: d.confidence,
                    px_per_m: d.px_per_m,
                });
            }
            Err(e) => {
                self.last_target_px = None;
                report.target_miss = Some(e.to_string());
            }
        }
    }

    /// The obstacles in the whole image, binned.
    fn obstacles(
        &mut self,
        req: &FrameRequest,
        source: &mut dyn FrameSource,
        report: &mut FrameReport,
    ) {
        let (w, h) = (f64::from(req.image_px.0), f64::from(req.image_px.1));
        let view = View {
            u0: -w / 2.0,
            v0: -h / 2.0,
            step: OBSTACLE_VIEW_STEP,
            width: (w / OBSTACLE_VIEW_STEP).floor().max(1.0) as u32,
            height: (h / OBSTACLE_VIEW_STEP).floor().max(1.0) as u32,
        };
        let Some(image) = source.view(&view) else {
            return;
        };
        let lens = image_lens(req);
        let det = self.obstacles.get_or_insert_with(|| {
            ObstacleDetector::new(ObstacleParams::default()).with_lens(lens)
        });
        let rot = Prior::rotation(req.omega_body_rad_s, req.interval_s, req.f_px);
        if let Ok(found) = det.update(&image, &view, Some(&rot)) {
            report.obstacles = found
                .into_iter()
                .map(|o| ObstacleReport {
                    id: o.id,
                    region: o.region,
                    features: o.features,
                })
                .collect();
        }
    }
}

/// A frame source that adds the time of each call to `s`.
struct Timed<'a> {
    source: &'a mut dyn FrameSource,
    s: f64,
}

impl FrameSource for Timed<'_> {
    fn section(&mut self) -> GrayImage {
        let t0 = Instant::now();
        let section = self.source.section();
        self.s += t0.elapsed().as_secs_f64();
        section
    }

    fn view(&mut self, view: &View) -> Option<GrayImage> {
        let t0 = Instant::now();
        let image = self.source.view(view);
        self.s += t0.elapsed().as_secs_f64();
        image
    }
}

impl FrameVision for InLoop {
    fn frame(&mut self, req: &FrameRequest, source: &mut dyn FrameSource) -> FrameReport {
        let mut timed = Timed { source, s: 0.0 };
        let report = self.measure(req, &mut timed);
        self.frames_fetched += 1;
        self.fetch_s += timed.s;
        report
    }
}

impl InLoop {
    /// The report of a frame: the flow, the target and the obstacles, as `req` asks.
    fn measure(&mut self, req: &FrameRequest, source: &mut dyn FrameSource) -> FrameReport {
        let mut report = FrameReport::default();
        if req.flow {
            let section = source.section();
            if let Some(kept) = &mut self.kept_frames {
                kept.push((req.t_s, section.clone()));
            }
            self.flow(req, section, &mut report);
        }
        let t0 = Instant::now();
        if req.target {
            self.target(req, source, &mut report);
        }
        if req.obstacles {
            self.obstacles(req, source, &mut report);
        }
        report.detect_ms = t0.elapsed().as_secs_f64() * 1e3;
        self.detect_s += report.detect_ms / 1e3;
        report
    }
}

/// The lens a frame's views are seen through, for the detectors.
fn image_lens(req: &FrameRequest) -> Option<ImageLens> {
    req.lens.map(|lens| ImageLens {
        lens,
        image_px: req.image_px,
        f_ideal_px: req.f_px,
    })
}
