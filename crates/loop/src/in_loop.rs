//! Vision in the loop: ofvision's pipeline ([`ofvision::pipeline::InLoop`], re-exported here)
//! as the simulator's vision layer, and the scenario glue: which estimator a scenario names,
//! its lens, flying it, its provenance.

use ofsim::camera::CameraParams;
use ofsim::frames::VisionRow;
use ofsim::metrics::Summary;
use ofsim::scenario::{Origin, Override, Scenario, ScenarioError, ScenarioErrorKind};
use ofsim::sensors::FlowSensorMode;
use ofsim::sim::{run_with_vision, LogRow};
use ofvision::estimators::Tuning;
use ofvision::lens::SectionLens;
use ofvision::{AffineEstimator, EstimateError, EstimatorKind};
use std::fmt;

pub use ofvision::pipeline::{InLoop, OBSTACLE_VIEW_STEP};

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
/// error that names the key: a scenario that measures nothing from frames, a flow from frames
/// whose section (`camera.section_px`) is smaller than any estimator measures
/// ([`ofvision::MIN_FRAME_PX`]: every frame would be refused), an estimator
/// ofvision does not have, a parameter of `flow.estimator_params` it does not have or out of
/// its range (the estimator is built with them to check). A scenario whose flow is not from the frames (but its target or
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
    let section = sc.camera.section_px;
    if matches!(sc.flow, FlowSensorMode::Vision { .. }) && section < ofvision::MIN_FRAME_PX {
        return Err(error(
            "camera.section_px",
            ScenarioErrorKind::OutOfRange(format!(
                "the flow from frames needs a section of at least {} px, the smallest frame \
                 the estimators measure (is {section} px)",
                ofvision::MIN_FRAME_PX
            )),
        ));
    }
    let kind = match &sc.flow {
        FlowSensorMode::Vision {
            estimator: Some(name),
            ..
        } => name
            .parse()
            .map_err(|e: ofvision::estimators::UnknownEstimator| {
                error(
                    "flow.estimator",
                    ScenarioErrorKind::WrongType(e.to_string()),
                )
            })?,
        _ => EstimatorKind::default(),
    };
    kind.build_tuned(&tuning_of(sc)?).map_err(|e| match e {
        EstimateError::BadParameter(p) => error(
            &format!("flow.estimator_params.{}", p.name),
            ScenarioErrorKind::OutOfRange(format!("must be {} (is {})", p.allowed, p.value)),
        ),
        e => error(
            "flow.estimator",
            ScenarioErrorKind::WrongType(e.to_string()),
        ),
    })?;
    Ok(kind)
}

/// The estimator parameters a scenario sets (`flow.estimator_params`), or the error that names
/// one ofvision's estimators do not have.
pub fn tuning_of(sc: &Scenario) -> Result<Tuning, ScenarioError> {
    let FlowSensorMode::Vision {
        estimator_params, ..
    } = &sc.flow
    else {
        return Ok(Tuning::new());
    };
    estimator_params
        .iter()
        .try_fold(Tuning::new(), |t, (name, v)| t.set(name, *v))
        .map_err(|e| ScenarioError {
            origin: Origin::File(sc.name.clone()),
            key: Some(format!("flow.estimator_params.{}", e.0)),
            line: None,
            kind: ScenarioErrorKind::WrongType(e.to_string()),
        })
}

/// A `kind` estimator with the scenario's parameters (`flow.estimator_params`) over its
/// defaults.
pub fn build_estimator(
    sc: &Scenario,
    kind: EstimatorKind,
) -> Result<Box<dyn AffineEstimator>, LoopError> {
    let tuning = tuning_of(sc).map_err(LoopError::Scenario)?;
    kind.build_tuned(&tuning).map_err(LoopError::Estimator)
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
    let layer = InLoop::new(build_estimator(sc, kind)?);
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
    let mut layer = layer.with_pad_corner_window(pad_corner_window(sc));
    let s = run_with_vision(sc, log, vision_log, &mut layer);
    Ok((s, layer))
}

/// The pad detector's fixed corner window `sc` asks for (`sensing.pad_corner_window_px`), or
/// none for the detector's own.
pub fn pad_corner_window(sc: &Scenario) -> Option<i32> {
    let px = sc.sensing.pad_corner_window_px;
    (px > 0).then(|| i32::try_from(px).unwrap_or(i32::MAX))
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
