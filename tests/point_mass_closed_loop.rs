//! The point-mass closed loop of the paper's scenarios through the Rust API: the translational
//! dynamics (2) flown by `ofcore`'s controller with ideal measurements.
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use ofcore::controller::{Controller, ControllerParams, Mode};
use ofcore::obstacle_avoidance::{gain_bound_m_s2, InfluenceSphere, ObstacleParams};
use ofcore::Vec3;
use ofuav::point_mass::{fly, Outcome, PointMassFlight};

const N: usize = 4;

fn paper_start() -> Vec3 {
    Vec3::new(20.0, 20.0, -20.0)
}

fn paper_obstacle() -> Vec3 {
    Vec3::new(3.0, 3.0, -2.5)
}

fn flight(obstacles: &[Option<Vec3>; N], mode: Mode) -> PointMassFlight<'_, N> {
    PointMassFlight::paper(obstacles, mode)
}

fn avoidance_params(k_o_m_s2: f32) -> ControllerParams<N> {
    let mut p = ControllerParams::<N>::paper();
    let d_o0 = (paper_obstacle() - paper_start()).norm();
    p.obstacles[0] = ObstacleParams {
        enabled: true,
        alpha: 0.5 / d_o0,
        k_o_m_s2,
    };
    p
}

#[test]
fn tracking_lands_at_the_target_under_half_a_metre_per_second() {
    // GIVEN the paper's start xi(0) = [20; 20; -20], v(0) = 0 and gains k_P = 2.5, k_I' = 0.25
    let mut ctrl = Controller::new(ControllerParams::<N>::paper()).unwrap();
    let none = [None; N];
    let mut max_speed = 0.0_f32;
    // WHEN it flies to the target
    let outcome = fly(&mut ctrl, &flight(&none, Mode::Tracking), |s| {
        max_speed = max_speed.max(s.v_ned_m_s.norm());
    });
    // THEN it lands at the target with an impact speed under 0.5 m/s
    let Outcome::Landed {
        impact_speed_m_s,
        landing_error_m,
        t_s,
    } = outcome
    else {
        panic!("did not land: {outcome:?}");
    };
    println!("impact {impact_speed_m_s:.3} m/s, error {landing_error_m:.3} m, t {t_s:.1} s, max speed {max_speed:.2}");
    assert!(impact_speed_m_s < 0.5, "impact {impact_speed_m_s} m/s");
    // On the straight line of slope 1 from [20; 20; -20], the skids touch (centre of mass at
    // 0.2 m) 0.2 * sqrt(2) = 0.283 m from the target horizontally.
    assert!(
        (landing_error_m - 0.2 * 2.0_f32.sqrt()).abs() < 0.01,
        "landing error {landing_error_m} m"
    );
    assert!(t_s > 10.0 && t_s < 60.0);
}

#[test]
fn the_approach_is_a_straight_line_of_constant_slope() {
    let mut ctrl = Controller::new(ControllerParams::<N>::paper()).unwrap();
    let none = [None; N];
    let mut worst = 0.0_f32;
    let dir = -paper_start().normalize();
    fly(&mut ctrl, &flight(&none, Mode::Tracking), |s| {
        let off_line = (s.xi_ned_m - dir * s.xi_ned_m.dot(&dir)).norm();
        worst = worst.max(off_line);
    });
    assert!(worst < 1e-3, "left the straight line by {worst} m");
}

struct AvoidanceRun {
    outcome: Outcome,
    min_clearance_m: f32,
    entries: usize,
    exits: usize,
    time_inside_s: f32,
}

fn fly_with_obstacle(mode: Mode, k_o_m_s2: f32) -> AvoidanceRun {
    let mut ctrl = Controller::new(avoidance_params(k_o_m_s2)).unwrap();
    let obstacles = [Some(paper_obstacle()), None, None, None];
    let sphere = InfluenceSphere {
        center_ned_m: paper_obstacle(),
        radius_m: 0.5,
    };
    let mut inside = false;
    let (mut entries, mut exits) = (0, 0);
    let mut min_clearance_m = f32::INFINITY;
    let mut time_inside_s = 0.0;
    let outcome = fly(&mut ctrl, &flight(&obstacles, mode), |s| {
        let d = (s.xi_ned_m - sphere.center_ned_m).norm();
        min_clearance_m = min_clearance_m.min(d);
        let now = sphere.contains(&s.xi_ned_m);
        if now {
            time_inside_s += 0.002;
        }
        if now && !inside {
            entries += 1;
        }
        if !now && inside {
            exits += 1;
        }
        inside = now;
    });
    AvoidanceRun {
        outcome,
        min_clearance_m,
        entries,
        exits,
        time_inside_s,
    }
}

fn assert_lands(outcome: &Outcome) {
    let Outcome::Landed {
        impact_speed_m_s,
        landing_error_m,
        ..
    } = *outcome
    else {
        panic!("did not land: {outcome:?}");
    };
    assert!(impact_speed_m_s < 0.5, "impact {impact_speed_m_s} m/s");
    assert!(landing_error_m < 0.5, "landing error {landing_error_m} m");
}

#[test]
fn avoidance_leaves_the_influence_sphere_never_returns_and_lands() {
    // GIVEN the paper's obstacle at [3; 3; -2.5], k_o = 21, alpha = 0.5 / d_o(0): the straight
    // line passes 0.41 m from it, inside the 0.5 m sphere B_o, at about 2.4 m/s.
    let without = fly_with_obstacle(Mode::Tracking, 21.0);
    assert_eq!(
        without.entries, 1,
        "the unperturbed path must cross B_o for the test to mean anything"
    );
    // WHEN it flies with avoidance, at the paper's gain and at the sufficient bound (14)
    for k_o in [21.0, 80.0] {
        let with = fly_with_obstacle(Mode::TrackingWithAvoidance, k_o);
        println!(
            "k_o {k_o}: clearance {:.3} m (without {:.3}), {:.3} s inside B_o (without {:.3}), entries {} exits {}; {:?}",
            with.min_clearance_m,
            without.min_clearance_m,
            with.time_inside_s,
            without.time_inside_s,
            with.entries,
            with.exits,
            with.outcome
        );
        // THEN it enters B_o once, leaves it, never returns ...
        assert_eq!((with.entries, with.exits), (1, 1));
        // ... the repulsion acted: it is pushed out sooner and passes farther ...
        assert!(with.min_clearance_m > without.min_clearance_m + 0.005);
        assert!(with.time_inside_s < 0.9 * without.time_inside_s);
        // ... and it lands at the target under 0.5 m/s
        assert_lands(&with.outcome);
    }
}

#[test]
fn the_papers_gain_is_below_the_sufficient_bound() {
    let ctrl = Controller::new(avoidance_params(21.0)).unwrap();
    let k_i = 0.25 * 3.0_f32.sqrt();
    let bound = gain_bound_m_s2(
        k_i,
        ctrl.params().k_p_m_s,
        paper_start().norm(),
        &Vec3::zeros(),
        0.5,
    )
    .unwrap();
    assert!((bound - 75.0).abs() < 0.01);
    assert!(ctrl.params().obstacles[0].k_o_m_s2 < bound);
}
