//! The last test of the failure detector, for every estimator: an estimate on ground that
//! repeats itself within the motion's uncertainty is refused ([`crate::repetition`]).
//!
//! The uncertainty is the prior's: with a gyro prior the motion is within
//! [`PRIOR_UNCERTAINTY_PX`] of it; without one, anywhere the trackers search
//! ([`NO_PRIOR_UNCERTAINTY_PX`]). The estimate lies `d` from the prior (the identity without
//! one) at the section's farthest corner; a repeat within `d + U` makes it ambiguous.

use super::EstimatorParameters;
use crate::lens::SectionLens;
use crate::prior::Prior;
use crate::repetition::nearest_repeat;
use crate::{AffineEstimator, Estimate, EstimateError, GrayImage};

/// How far the motion may be from the gyro prior, px. Ours: 8. The prior is the rotation the
/// gyros measure over the interval and the last translation; it is off by the change of the
/// translational flow between frames, `f dv dt / h` (300 px x 0.5 m/s x 0.04 s / 1 m = 6 px:
/// a velocity change of 0.5 m/s in one frame interval, 1 m above the ground), with margin.
pub const PRIOR_UNCERTAINTY_PX: f64 = 8.0;
/// How far the motion may be from the identity without a prior, px. Ours: 50, the range the
/// trackers search (four pyramid levels: the corruption suite's shifts).
pub const NO_PRIOR_UNCERTAINTY_PX: f64 = 50.0;

/// An estimator whose estimates pass the repetition test: every estimator
/// [`super::EstimatorKind::build`] makes; wrap one of your own (or one with other parameters)
/// with [`Unambiguous::new`].
pub struct Unambiguous(Box<dyn AffineEstimator>);

impl Unambiguous {
    /// `inner`, its estimates passing the repetition test last.
    pub fn new(inner: Box<dyn AffineEstimator>) -> Self {
        Self(inner)
    }
}

impl AffineEstimator for Unambiguous {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn parameters(&self) -> EstimatorParameters {
        self.0.parameters()
    }

    fn estimate_with(
        &mut self,
        prev: &GrayImage,
        curr: &GrayImage,
        prior: Option<&Prior>,
    ) -> Result<Estimate, EstimateError> {
        let e = self.0.estimate_with(prev, curr, prior)?;
        let (from, u, from_name) = match prior {
            Some(p) => (*p, PRIOR_UNCERTAINTY_PX, "prior"),
            None => (Prior::IDENTITY, NO_PRIOR_UNCERTAINTY_PX, "identity"),
        };
        let estimate = Prior {
            a: e.a,
            b_px: e.b_px,
        };
        let d = estimate.corner_distance_px(&from, prev.width, prev.height);
        match nearest_repeat(prev, d + u)? {
            None => Ok(e),
            Some(rep) => Err(EstimateError::Rejected(format!(
                "the ground repeats itself {:.1} px away (correlation {:.2}), within the \
                 motion's uncertainty (the estimate's {d:.1} px from the {from_name} plus {u} \
                 px): it may be an alias of the motion",
                rep.distance_px(),
                rep.ncc,
            ))),
        }
    }

    fn set_lens(&mut self, lens: Option<SectionLens>) {
        self.0.set_lens(lens);
    }
}
