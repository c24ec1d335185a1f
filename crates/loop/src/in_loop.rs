//! Vision in the loop: an [`ofvision::AffineEstimator`] as the simulator's
//! [`FrameEstimator`], with the statistics of its calls.

use ofio::GrayImage;
use ofsim::metrics::Summary;
use ofsim::scenario::{Origin, Override, Scenario, ScenarioError, ScenarioErrorKind};
use ofsim::sensors::{FlowSensorMode, FrameEstimator};
use ofsim::sim::{run_with_vision, LogRow};
use ofvision::{AffineEstimator, EstimateError, EstimatorKind};
use std::fmt;

/// An estimator with the statistics of its calls, as the simulator's frame estimator.
pub struct InLoop {
    /// The estimator.
    pub estimator: Box<dyn AffineEstimator>,
    /// Frames estimated.
    pub frames: u64,
    /// Failed estimates (sent with quality 0, which the controller refuses).
    pub failures: u64,
    /// Time spent estimating, s.
    pub estimate_s: f64,
}

impl InLoop {
    /// Wrap an estimator.
    pub fn new(estimator: Box<dyn AffineEstimator>) -> Self {
        Self {
            estimator,
            frames: 0,
            failures: 0,
            estimate_s: 0.0,
        }
    }

    /// Mean time per estimate, ms (0 before any).
    pub fn ms_per_estimate(&self) -> f64 {
        1e3 * self.estimate_s / self.frames.max(1) as f64
    }
}

impl FrameEstimator for InLoop {
    fn estimate_frames(
        &mut self,
        prev: &GrayImage,
        curr: &GrayImage,
    ) -> Option<(ofcore::affine_flow::AffineDisplacement, u8)> {
        let t0 = std::time::Instant::now();
        let r = self.estimator.estimate(prev, curr);
        self.estimate_s += t0.elapsed().as_secs_f64();
        self.frames += 1;
        match r {
            Ok(e) => Some((e.displacement(), e.quality)),
            Err(_) => {
                self.failures += 1;
                None
            }
        }
    }
}

/// Why a scenario cannot be flown with vision.
#[derive(Debug)]
pub enum LoopError {
    /// Its flow sensor is not `vision`, or its estimator is not one of ofvision's.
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

/// The estimator a vision scenario names (`flow.estimator`; absent: ofvision's default), or
/// the error that names the key: a scenario whose flow sensor is not `vision`, an estimator
/// ofvision does not have.
pub fn estimator_of(sc: &Scenario) -> Result<EstimatorKind, ScenarioError> {
    let error = |key: &str, kind| ScenarioError {
        origin: Origin::File(sc.name.clone()),
        key: Some(key.into()),
        line: None,
        kind,
    };
    let FlowSensorMode::Vision { estimator, .. } = &sc.flow else {
        return Err(error(
            "flow.mode",
            ScenarioErrorKind::Invalid("the flow sensor is not `vision` (ofsim flies the others)"),
        ));
    };
    match estimator {
        None => Ok(EstimatorKind::default()),
        Some(name) => name
            .parse()
            .map_err(|e: ofvision::estimators::UnknownEstimator| {
                error(
                    "flow.estimator",
                    ScenarioErrorKind::WrongType(e.to_string()),
                )
            }),
    }
}

/// Load a scenario file for vision in the loop: its flow sensor must be `vision` and its
/// estimator one of ofvision's; the error names the file.
pub fn load(path: &std::path::Path, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    let sc = Scenario::load(path, overrides)?;
    estimator_of(&sc).map_err(|e| ScenarioError {
        origin: Origin::File(path.display().to_string()),
        ..e
    })?;
    Ok(sc)
}

/// Fly a scenario whose flow sensor is `vision` with `estimator` (default: the scenario's).
pub fn fly(
    sc: &Scenario,
    estimator: Option<EstimatorKind>,
    log: Option<&mut Vec<LogRow>>,
) -> Result<(Summary, InLoop), LoopError> {
    let named = estimator_of(sc).map_err(LoopError::Scenario)?;
    let kind = estimator.unwrap_or(named);
    let mut est = InLoop::new(kind.build().map_err(LoopError::Estimator)?);
    let s = run_with_vision(sc, log, &mut est);
    Ok((s, est))
}
