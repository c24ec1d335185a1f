//! Vision in the loop: ofvision's estimator, pad tracker and obstacle detector as the
//! simulator's vision layer ([`ofsim::sensors::FrameVision`]), with the statistics of their
//! calls.
//!
//! Each frame it asks the simulator for the views it needs and no more:
//! * the flow: the central section, estimated against the last one from the gyro prior
//!   ([`ofvision::prior::GyroPredictor`]: the interval's rotation and the last translation);
//! * the target: the view [`ofvision::target::PadTracker`] plans (a window of at most 128 px
//!   around the pad, or the whole image while it searches), the pad moved by the rotation the
//!   rates predict;
//! * the obstacles: the whole image binned by [`OBSTACLE_VIEW_STEP`] (300 x 300 px of our
//!   900 x 900 image), fed to [`ofvision::obstacles::ObstacleDetector`] with the rotation
//!   prior.
//!
//! A camera delivers the whole image; the views are what the detectors would crop and bin of
//! it. The renderer draws only them, which is what keeps the simulation fast.

use ofio::{GrayImage, View};
use ofsim::camera::CameraParams;
use ofsim::frames::VisionRow;
use ofsim::metrics::Summary;
use ofsim::scenario::{Origin, Override, Scenario, ScenarioError, ScenarioErrorKind};
use ofsim::sensors::vision::{
    FlowReport, FlowStats, FrameReport, FrameRequest, FrameSource, FrameVision, ObstacleReport,
    TargetReport,
};
use ofsim::sensors::FlowSensorMode;
use ofsim::sim::{run_with_vision, LogRow};
use ofvision::lens::{ImageLens, SectionLens};
use ofvision::obstacles::{ObstacleDetector, ObstacleParams};
use ofvision::prior::{GyroPredictor, Prior};
use ofvision::target::{ImageFrame, PadDetector, PadSpec, PadTracker};
use ofvision::{AffineEstimator, EstimateError, EstimatorKind};
use std::fmt;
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
    /// Frames estimated.
    pub frames: u64,
    /// Failed estimates (sent with quality 0, which the controller refuses).
    pub failures: u64,
    /// Time spent estimating, s.
    pub estimate_s: f64,
    /// Time spent finding the target and the obstacles, s.
    pub detect_s: f64,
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
            frames: 0,
            failures: 0,
            estimate_s: 0.0,
            detect_s: 0.0,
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

    /// Mean time per estimate, ms (0 before any).
    pub fn ms_per_estimate(&self) -> f64 {
        1e3 * self.estimate_s / self.frames.max(1) as f64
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
            self.tracker = PadDetector::new(PadSpec::nested_aruco()).ok().map(|d| {
                let d = d.with_lens(lens);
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

impl FrameVision for InLoop {
    fn frame(&mut self, req: &FrameRequest, source: &mut dyn FrameSource) -> FrameReport {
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

/// Why a scenario cannot be flown with vision.
#[derive(Debug)]
pub enum LoopError {
    /// It measures nothing from the frames, or its estimator is not one of ofvision's.
    Scenario(ScenarioError),
    /// The estimator could not be made (OpenCV).
    Estimator(EstimateError),
}

impl fmt::Display for LoopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Scenario(e) => e.fmt(f),
            Self::Estimator(e) => write!(f, "cannot make the estimator: {e}"),
        }
    }
}

impl std::error::Error for LoopError {}

/// The estimator a scenario names (`flow.estimator`; absent: ofvision's default), or the
/// error that names the key: a scenario that measures nothing from frames, an estimator
/// ofvision does not have. A scenario whose flow is not from the frames (but its target or
/// obstacles are) gets the default, unused for the flow.
pub fn estimator_of(sc: &Scenario) -> Result<EstimatorKind, ScenarioError> {
    let error = |key: &str, kind| ScenarioError {
        origin: Origin::File(sc.name.clone()),
        key: Some(key.into()),
        line: None,
        kind,
    };
    if !sc.needs_vision() {
        return Err(error(
            "flow.mode",
            ScenarioErrorKind::Invalid(
                "nothing is measured from frames (flow mode, sensing.target and sensing.obstacles are not `vision`): ofsim flies it",
            ),
        ));
    }
    let FlowSensorMode::Vision {
        estimator: Some(name),
        ..
    } = &sc.flow
    else {
        return Ok(EstimatorKind::default());
    };
    name.parse()
        .map_err(|e: ofvision::estimators::UnknownEstimator| {
            error(
                "flow.estimator",
                ScenarioErrorKind::WrongType(e.to_string()),
            )
        })
}

/// Load a scenario file for vision in the loop: it must measure something from frames, and its
/// estimator be one of ofvision's; the error names the file.
pub fn load(path: &std::path::Path, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    let sc = Scenario::load(path, overrides)?;
    estimator_of(&sc).map_err(|e| ScenarioError {
        origin: Origin::File(path.display().to_string()),
        ..e
    })?;
    Ok(sc)
}

/// Fly a scenario with vision in the loop, the flow measured by `estimator` (default: the
/// scenario's). `log` receives the flight's rows, `vision_log` one row per frame.
pub fn fly(
    sc: &Scenario,
    estimator: Option<EstimatorKind>,
    log: Option<&mut Vec<LogRow>>,
    vision_log: Option<&mut Vec<VisionRow>>,
) -> Result<(Summary, InLoop), LoopError> {
    let named = estimator_of(sc).map_err(LoopError::Scenario)?;
    let kind = estimator.unwrap_or(named);
    let layer = InLoop::new(kind.build().map_err(LoopError::Estimator)?);
    fly_with(sc, layer, log, vision_log)
}

/// [`fly`] with a layer of the caller's ([`InLoop::keeping_frames`], for instance).
pub fn fly_with(
    sc: &Scenario,
    mut layer: InLoop,
    log: Option<&mut Vec<LogRow>>,
    vision_log: Option<&mut Vec<VisionRow>>,
) -> Result<(Summary, InLoop), LoopError> {
    estimator_of(sc).map_err(LoopError::Scenario)?;
    layer.estimator.set_lens(section_lens(&sc.camera));
    let s = run_with_vision(sc, log, vision_log, &mut layer);
    Ok((s, layer))
}

/// The lens a frame's views are seen through, for the detectors.
fn image_lens(req: &FrameRequest) -> Option<ImageLens> {
    req.lens.map(|lens| ImageLens {
        lens,
        image_px: req.image_px,
        f_ideal_px: req.f_px,
    })
}

/// The lens the estimators measure the section of `camera` through ([`ofvision::lens`]): its
/// central section, the ideal pinhole of `f_px`; none for a pinhole camera.
pub fn section_lens(camera: &CameraParams) -> Option<SectionLens> {
    let lens = camera.lens.filter(|_| camera.distorts())?;
    let (w, h, s) = (
        f64::from(camera.width_px),
        f64::from(camera.height_px),
        f64::from(camera.section_px),
    );
    Some(SectionLens {
        lens,
        origin_px: ((w - s) / 2.0, (h - s) / 2.0),
        section_px: (camera.section_px, camera.section_px),
        f_ideal_px: camera.f_px,
    })
}

/// The provenance of a flight whose frames `estimator` measured: the version, the scenario as
/// flown, and the estimator with its parameters.
pub fn provenance(sc: &Scenario, estimator: &dyn AffineEstimator) -> ofsim::provenance::Provenance {
    let p = ofsim::provenance::Provenance::of(sc);
    match serde_json::to_value(estimator.parameters()) {
        Ok(v) => p.with_estimator(v),
        // Parameters are plain numbers and names: this cannot fail; record the name alone.
        Err(_) => p.with_estimator(serde_json::json!({ "name": estimator.name() })),
    }
}
