//! The main job until the rigid-body simulator lands: the paper's scenarios flown by `ofcore`
//! against a point mass with ideal measurements, and a summary beside the paper's statements.
//!
//! `cargo xtask demo` (or `cargo run --release --example point_mass_demo`)

use ofcore::controller::{Controller, ControllerParams, Mode};
use ofcore::gain_design::{design_tracking_gains, TrackingGainSpec};
use ofcore::obstacle_avoidance::{gain_bound_m_s2, ObstacleParams};
use ofcore::Vec3;
use ofuav::point_mass::{fly, Outcome, PointMassFlight};

const N: usize = 4;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let gains = design_tracking_gains(&TrackingGainSpec::PAPER)?;
    println!(
        "gain design (21): k_P = {:.3} m/s, k_I' = {:.3} 1/s, double pole at d = {:.2} m  (paper: 2.5, 0.25)",
        gains.k_p_m_s, gains.k_i_prime_1_s, gains.double_pole_height_m
    );
    let start = Vec3::new(20.0, 20.0, -20.0);
    let obstacle = Vec3::new(3.0, 3.0, -2.5);
    let none = [None; N];
    let with_obstacle = [Some(obstacle), None, None, None];

    println!("\n| scenario | outcome | paper |");
    println!("|---|---|---|");
    let mut ctrl = Controller::new(ControllerParams::<N>::paper())?;
    let out = fly(
        &mut ctrl,
        &PointMassFlight::paper(&none, Mode::Tracking),
        |_| {},
    );
    println!(
        "| tracking (Fig. 4) | {} | lands, impact under 0.5 m/s |",
        describe(&out)
    );

    let mut params = ControllerParams::<N>::paper();
    let d_o0 = (obstacle - start).norm();
    params.obstacles[0] = ObstacleParams {
        enabled: true,
        alpha: 0.5 / d_o0,
        k_o_m_s2: 21.0,
    };
    let mut ctrl = Controller::new(params)?;
    let mut min_clearance = f32::INFINITY;
    let out = fly(
        &mut ctrl,
        &PointMassFlight::paper(&with_obstacle, Mode::TrackingWithAvoidance),
        |s| {
            min_clearance = min_clearance.min((s.xi_ned_m - obstacle).norm());
        },
    );
    let k_i = gains.k_i_prime_1_s / (start.z.abs() / start.norm());
    let bound = gain_bound_m_s2(k_i, gains.k_p_m_s, start.norm(), &Vec3::zeros(), 0.5)?;
    println!(
        "| avoidance (Fig. 5-6), k_o = 21 | {}; closest {:.3} m from the obstacle (B_o radius 0.5 m) | obstacle avoided, lands |",
        describe(&out),
        min_clearance
    );
    println!("\ngain bound (14): k_o > {bound:.1} m/s^2 is sufficient, not necessary; the paper flies k_o = 21, {:.1} below it", bound - 21.0);
    println!("(point mass, ideal measurements; `cargo xtask demo` flies the rigid-body simulator)");
    Ok(())
}

fn describe(o: &Outcome) -> String {
    match o {
        Outcome::Landed {
            impact_speed_m_s,
            landing_error_m,
            t_s,
        } => format!("landed after {t_s:.1} s, impact {impact_speed_m_s:.3} m/s, {landing_error_m:.2} m from the target"),
        Outcome::Timeout => "timeout".into(),
    }
}
