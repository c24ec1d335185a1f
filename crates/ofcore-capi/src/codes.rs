//! Every code that crosses the C boundary: fixed-width integers with named constants (a Rust
//! enum is never written by C). The constants are checked at compile time against ofcore's
//! enum discriminants, so the header and the core cannot drift apart.

use ofcore::affine_flow::DivergenceForm;
use ofcore::command_mapping::Inversion;
use ofcore::controller::{Fallback, Mode, SignalStatus};

/// The version of this ABI: a caller compiled against another header must not call in.
/// Bumped on every change of a struct's layout or a function's signature.
pub const OF_ABI_VERSION: u32 = 7;

/// Obstacle slots of the C controller.
pub const OF_MAX_OBSTACLES: usize = 16;

/// The result of every call.
pub type OfStatus = i32;
/// Success.
pub const OF_OK: OfStatus = 0;
/// A pointer argument was null.
pub const OF_ERR_NULL_POINTER: OfStatus = 1;
/// The controller storage was not initialised by `of_controller_init` (or was copied
/// elsewhere since: initialise the copy).
pub const OF_ERR_NOT_INITIALISED: OfStatus = 2;
/// A parameter is invalid (ofcore's `ControllerParams::validate`), or a parameter code names
/// no value. The controller is left uninitialised.
pub const OF_ERR_BAD_PARAMS: OfStatus = 3;
/// An input is invalid: a time step outside `(0, validity.max_dt_s]`, a mode or flow-kind code
/// that names none, a slot out of range, a non-finite argument. Functions that produce a command
/// still write a finite one.
pub const OF_ERR_BAD_INPUT: OfStatus = 4;
/// The controller storage is not aligned to 16 bytes.
pub const OF_ERR_MISALIGNED: OfStatus = 5;

/// Mode: eq (9), tracking.
pub const OF_MODE_TRACKING: u8 = 0;
/// Mode: eq (13)/(18), tracking with obstacle avoidance.
pub const OF_MODE_TRACKING_WITH_AVOIDANCE: u8 = 1;
/// Mode: eq (29), constant flow with the vertical hold.
pub const OF_MODE_CONSTANT_FLOW: u8 = 2;
/// Mode: flow braking to zero velocity.
pub const OF_MODE_HOVER: u8 = 3;

/// Flow kind: no flow this step.
pub const OF_FLOW_KIND_NONE: u8 = 0;
/// Flow kind: `w_ned_1_s` holds the translational flow.
pub const OF_FLOW_KIND_NED: u8 = 1;
/// Flow kind: `affine_a`, `affine_b_px` and `frame_dt_s` hold an affine displacement for eq (28).
pub const OF_FLOW_KIND_AFFINE: u8 = 2;

/// Signal state: a valid measurement arrived this step.
pub const OF_SIGNAL_FRESH: u8 = 0;
/// Signal state: none arrived; the last valid one stands in.
pub const OF_SIGNAL_HELD: u8 = 1;
/// Signal state: none within the hold time.
pub const OF_SIGNAL_LOST: u8 = 2;

/// Fallback: the mode's own law ran.
pub const OF_FALLBACK_NONE: u8 = 0;
/// Fallback: no attitude, level hover.
pub const OF_FALLBACK_NO_ATTITUDE: u8 = 1;
/// Fallback: no flow, climb then level hover.
pub const OF_FALLBACK_NO_FLOW: u8 = 2;
/// Fallback: no target, brake to hover on the flow.
pub const OF_FALLBACK_NO_TARGET: u8 = 3;

/// Saturation bit: the force did not point up (level attitude at minimum thrust).
pub const OF_SATURATION_NOT_UPWARD: u8 = 1;
/// Saturation bit: the tilt limit scaled the horizontal force down.
pub const OF_SATURATION_TILT: u8 = 2;
/// Saturation bit: the thrust was clamped to its maximum.
pub const OF_SATURATION_THRUST_MAX: u8 = 4;
/// Saturation bit: the thrust was raised to its minimum.
pub const OF_SATURATION_THRUST_MIN: u8 = 8;

/// `k_I`: fixed.
pub const OF_INTEGRAL_GAIN_FIXED: u8 = 0;
/// `k_I`: `k_I' / <p, eta>` latched at the first target sighting.
pub const OF_INTEGRAL_GAIN_FROM_LINE_OF_SIGHT: u8 = 1;

/// Eq (22): the exact inversion.
pub const OF_INVERSION_EXACT: u8 = 0;
/// Eq (22): the paper's small-angle law.
pub const OF_INVERSION_PAPER: u8 = 1;

/// Eq (28): the divergence from `A_11` only, as printed.
pub const OF_DIVERGENCE_A11: u8 = 0;
/// Eq (28): the divergence from `(A_11 + A_22) / 2`.
pub const OF_DIVERGENCE_MEAN_DIAGONAL: u8 = 1;

const _: () = {
    assert!(OF_MODE_TRACKING == Mode::Tracking as u8);
    assert!(OF_MODE_TRACKING_WITH_AVOIDANCE == Mode::TrackingWithAvoidance as u8);
    assert!(OF_MODE_CONSTANT_FLOW == Mode::ConstantFlow as u8);
    assert!(OF_MODE_HOVER == Mode::Hover as u8);
    assert!(OF_SIGNAL_FRESH == SignalStatus::Fresh as u8);
    assert!(OF_SIGNAL_HELD == SignalStatus::Held as u8);
    assert!(OF_SIGNAL_LOST == SignalStatus::Lost as u8);
    assert!(OF_FALLBACK_NONE == Fallback::None as u8);
    assert!(OF_FALLBACK_NO_ATTITUDE == Fallback::NoAttitude as u8);
    assert!(OF_FALLBACK_NO_FLOW == Fallback::NoFlow as u8);
    assert!(OF_FALLBACK_NO_TARGET == Fallback::NoTarget as u8);
    assert!(OF_INVERSION_EXACT == Inversion::Exact as u8);
    assert!(OF_INVERSION_PAPER == Inversion::Paper as u8);
    assert!(OF_DIVERGENCE_A11 == DivergenceForm::A11 as u8);
    assert!(OF_DIVERGENCE_MEAN_DIAGONAL == DivergenceForm::MeanDiagonal as u8);
};
