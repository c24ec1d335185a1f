//! The law of the mode, or the fallback that replaces it when a signal is lost (the module
//! doc's table of [`crate::controller`]).

use super::height_stage::HeightNow;
use super::measurements::Mode;
use super::params::ControllerParams;
use super::search_budget::SearchBudget;
use super::status::{Fallback, SignalStatus, Status};
use crate::constant_flow::ConstantFlow;
use crate::target_tracking::tracking_force_ned;
use crate::{e_z, Vec3};

/// What the law is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LawInputs {
    /// An attitude is in force.
    pub has_attitude: bool,
    /// The flow the law flies on (filtered, less the bias), NED, 1/s.
    pub w_ned_1_s: Option<Vec3>,
    /// `R p`, NED, unit.
    pub target_dir_ned: Option<Vec3>,
    /// `k_I`, 1/s.
    pub k_i_1_s: f32,
    /// The summed repulsion of eq (18), NED, N.
    pub repulsion_ned_n: Vec3,
    /// Height above ground, m (validated).
    pub height_m: Option<f32>,
    /// Time since the flow was last valid, s.
    pub flow_age_s: f32,
    /// Time since the target's bearing was last valid, s.
    pub target_age_s: f32,
    /// The delay stage's scale on `k_P` (1: the paper's gain; below 1 near the ground with
    /// late measurements, [`super::params::DelayCompensation::max_gain_age`]).
    pub k_p_scale: f32,
}

/// Level hover: `-m g e_z`, N.
pub(crate) fn hover_force_ned<const N: usize>(p: &ControllerParams<N>) -> Vec3 {
    -e_z() * (p.mass_kg * p.gravity_m_s2)
}

/// The force `u` (NED, N) and the fallback in force; `search` is the target search's climb
/// budget, spent by the search and earned back while the target's direction is known.
pub(crate) fn command_force<const N: usize>(
    p: &ControllerParams<N>,
    mode: Mode,
    x: &LawInputs,
    (constant_flow, search): (&mut ConstantFlow, &mut SearchBudget),
    dt_s: f32,
) -> (Vec3, Fallback) {
    let hover = hover_force_ned(p);
    if x.target_dir_ned.is_some() {
        search.tracked(&p.target_search, dt_s);
    }
    let (Some(w), true) = (x.w_ned_1_s, x.has_attitude) else {
        return if x.has_attitude {
            (no_flow_force(p, x.flow_age_s), Fallback::NoFlow)
        } else {
            (hover, Fallback::NoAttitude)
        };
    };
    let k_p = p.k_p_m_s * x.k_p_scale;
    let brake = hover + w * (p.mass_kg * k_p);
    let track = |dir: &Vec3| tracking_force_ned(p.mass_kg, p.gravity_m_s2, k_p, x.k_i_1_s, &w, dir);
    match (mode, x.target_dir_ned) {
        (Mode::Hover, _) => (brake, Fallback::None),
        (Mode::ConstantFlow, _) => (constant_flow.update(&w, x.height_m, dt_s), Fallback::None),
        (Mode::Tracking | Mode::TrackingWithAvoidance, None) => (
            brake + search_force(p, search, x.target_age_s),
            Fallback::NoTarget,
        ),
        (Mode::Tracking, Some(dir)) => (track(&dir), Fallback::None),
        (Mode::TrackingWithAvoidance, Some(dir)) => {
            (track(&dir) + x.repulsion_ned_n, Fallback::None)
        }
    }
}

/// Without the target: the search climb's force beside the brake, `-m k_P c e_z`, after the
/// hold time for as long as `search` allows (`target_search.climb_s` when the target was tracked
/// for as long before: [`super::search_budget`]; params' [`super::params::TargetSearch`]).
fn search_force<const N: usize>(
    p: &ControllerParams<N>,
    search: &mut SearchBudget,
    target_age_s: f32,
) -> Vec3 {
    if search.climbs(target_age_s - p.hold.target_s) {
        -e_z() * (p.mass_kg * p.k_p_m_s * p.target_search.climb_flow_1_s)
    } else {
        Vec3::zeros()
    }
}

/// How long a lost flow is held, s: `hold.flow_s`, or, at a measured height `height_m` under
/// `no_flow.hold_below_m`, for as long as that height is measured (the no-flow fallback does
/// not climb in the last decimetres).
pub(crate) fn flow_hold_s<const N: usize>(p: &ControllerParams<N>, height_m: Option<f32>) -> f32 {
    if near_ground(p, height_m) {
        f32::INFINITY
    } else {
        p.hold.flow_s
    }
}

/// True at a measured height `height_m` under `no_flow.hold_below_m`: where a lost flow is
/// held for as long as the height is, and its vertical part may come from the height.
fn near_ground<const N: usize>(p: &ControllerParams<N>, height_m: Option<f32>) -> bool {
    matches!(height_m, Some(h) if h < p.no_flow.hold_below_m)
}

/// The flow the law flies on near the ground: a flow held (`status.flow`) at a measured
/// height under `no_flow.hold_below_m`, and older than that height (`flow_age_s`: frames
/// whose flow was refused while the pad was seen), takes its vertical component from the
/// height's rate ([`crate::height_flow`]), bounded by `validity.max_flow_1_s`, and flags
/// [`Status::flow_z_from_height`]. Between frames the flow and the height are as old, and the
/// flow stands as measured. The last measured flow may read a descent the vehicle has since
/// turned into a climb, or a climb into a fall (the hard touchdowns of the all-vision
/// avoidance campaign, README); the height, measured every frame, says which.
pub(crate) fn near_ground_flow<const N: usize>(
    p: &ControllerParams<N>,
    w_ned_1_s: Option<Vec3>,
    flow_age_s: f32,
    height: &HeightNow,
    status: &mut Status,
) -> Option<Vec3> {
    let near = near_ground(p, height.held_m);
    let newer = height.age_s < flow_age_s;
    match (w_ned_1_s, height.w_z_1_s) {
        (Some(mut w), Some(w_z)) if near && newer && status.flow == SignalStatus::Held => {
            let max = p.validity.max_flow_1_s;
            w.z = w_z.max(-max).min(max); // not `clamp`: it panics on a bad bound
            status.flow_z_from_height = true;
            Some(w)
        }
        _ => w_ned_1_s,
    }
}

/// The flow the law flies on when the ground's fails over the target: at a measured height
/// under `no_flow.from_target_below_m`, a ground flow older than the target's last bearing
/// (frames whose flow was refused while the target was seen, or a flow lost) is replaced by
/// the target's (`from_target`, [`crate::target_flow`]), each component bounded by
/// `validity.max_flow_1_s`, and flags [`Status::flow_from_target`]. A ground flow as fresh as
/// the bearing stands.
pub(crate) fn flow_from_target<const N: usize>(
    p: &ControllerParams<N>,
    w_ned_1_s: Option<Vec3>,
    from_target: Option<Vec3>,
    (flow_age_s, target_age_s): (f32, f32),
    height: &HeightNow,
    status: &mut Status,
) -> Option<Vec3> {
    let below = matches!(height.held_m, Some(h) if h < p.no_flow.from_target_below_m);
    let newer = target_age_s < flow_age_s;
    match from_target {
        Some(w) if below && newer => {
            let max = p.validity.max_flow_1_s;
            status.flow_from_target = true;
            Some(w.map(|c| c.max(-max).min(max))) // not `clamp`: it panics on a bad bound
        }
        _ => w_ned_1_s,
    }
}

/// Without flow: climb at `no_flow.climb_m_s2` for `no_flow.climb_s` after the hold time,
/// then level hover.
fn no_flow_force<const N: usize>(p: &ControllerParams<N>, flow_age_s: f32) -> Vec3 {
    let lost_for_s = flow_age_s - p.hold.flow_s;
    if lost_for_s <= p.no_flow.climb_s {
        -e_z() * (p.mass_kg * (p.gravity_m_s2 + p.no_flow.climb_m_s2))
    } else {
        hover_force_ned(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constant_flow::ConstantFlowParams;

    fn inputs() -> LawInputs {
        LawInputs {
            has_attitude: true,
            w_ned_1_s: Some(Vec3::new(-0.2, 0.0, 0.0)),
            target_dir_ned: Some(Vec3::z()),
            k_i_1_s: 0.25,
            repulsion_ned_n: Vec3::new(0.0, 5.0, 0.0),
            height_m: None,
            flow_age_s: 0.0,
            target_age_s: 0.0,
            k_p_scale: 1.0,
        }
    }

    #[test]
    fn each_fallback_replaces_the_law_when_its_signal_is_lost() {
        let p = ControllerParams::<1>::paper();
        let mut cf = ConstantFlow::new(ConstantFlowParams::PAPER, 94.0, 9.8, 2.5);
        let run = |x: &LawInputs, mode, cf: &mut ConstantFlow| {
            let mut search = SearchBudget::new(&p.target_search);
            command_force(&p, mode, x, (cf, &mut search), 0.01)
        };
        let no_att = LawInputs {
            has_attitude: false,
            ..inputs()
        };
        assert_eq!(
            run(&no_att, Mode::Tracking, &mut cf).1,
            Fallback::NoAttitude
        );
        let no_flow = LawInputs {
            w_ned_1_s: None,
            flow_age_s: 1.0,
            target_age_s: 0.0,
            ..inputs()
        };
        let (u, fb) = run(&no_flow, Mode::Tracking, &mut cf);
        assert_eq!(fb, Fallback::NoFlow);
        assert!(u.z < hover_force_ned(&p).z, "climbs: {u:?}");
        let no_target = LawInputs {
            target_dir_ned: None,
            ..inputs()
        };
        let (u, fb) = run(&no_target, Mode::TrackingWithAvoidance, &mut cf);
        assert_eq!(fb, Fallback::NoTarget);
        assert!(u.x < 0.0 && u.y == 0.0, "brakes, no repulsion: {u:?}");
        // Within the hold time: the brake alone; past it, the search climb's m k_P c upward for
        // climb_s; after that, the brake alone again.
        let brake = u;
        let climb = p.mass_kg * p.k_p_m_s * p.target_search.climb_flow_1_s;
        let at = |age_s: f32| {
            let x = LawInputs {
                target_age_s: age_s,
                ..no_target
            };
            run(
                &x,
                Mode::Tracking,
                &mut ConstantFlow::new(ConstantFlowParams::PAPER, 94.0, 9.8, 2.5),
            )
            .0
        };
        assert_eq!(at(p.hold.target_s), brake);
        assert!((at(p.hold.target_s + 0.5).z - (brake.z - climb)).abs() < 1e-3);
        assert_eq!(at(p.hold.target_s + p.target_search.climb_s + 0.1), brake);
        // Only the avoidance mode adds the repulsion.
        let (a, _) = run(&inputs(), Mode::TrackingWithAvoidance, &mut cf);
        let (b, _) = run(&inputs(), Mode::Tracking, &mut cf);
        assert_eq!(a - b, Vec3::new(0.0, 5.0, 0.0));
    }
}
