//! Vision in the simulator's loop: each camera frame's section is rendered by `ofsim`, an
//! [`AffineEstimator`] measures `A|b` between consecutive frames, and ofcore's eq (28) and filter
//! turn it into the flow the controller flies on.

use crate::AffineEstimator;
use ofsim::render::GrayImage;
use ofsim::scenario::Scenario;
use ofsim::sensors::{FlowSensorMode, FrameEstimator};
use ofsim::sim::{run_with_vision, LogRow, Summary};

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

/// Fly a scenario whose flow sensor is `vision` with the estimator it names (or `estimator`).
pub fn fly(
    sc: &Scenario,
    estimator: Option<&str>,
    log: Option<&mut Vec<LogRow>>,
) -> Result<(Summary, InLoop), String> {
    let name = match (&sc.flow, estimator) {
        (_, Some(n)) => n.to_owned(),
        (FlowSensorMode::Vision { estimator, .. }, None) => estimator.clone(),
        _ => return Err(format!("scenario `{}`: flow mode is not `vision`", sc.name)),
    };
    if !matches!(sc.flow, FlowSensorMode::Vision { .. }) {
        return Err(format!("scenario `{}`: flow mode is not `vision`", sc.name));
    }
    let mut est = InLoop::new(crate::estimators::by_name(&name)?);
    let s = run_with_vision(sc, log, &mut est);
    Ok((s, est))
}
