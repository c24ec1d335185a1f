//! Fig. 5-6 and the collision scenarios: each avoidance scenario flown with the repulsion and
//! again without it (the tracking law alone, same start, same seed), so that the report can say
//! whether the repulsion prevented anything.

use super::panels::{distance_panel, position_velocity_panels_both};
use super::{fmt_opt, Check, Verdict};
use crate::exit::CliError;
use crate::plot::{self, Dash, Path3d, Scene3d, Sphere3d, GREY, XYZ};
use crate::run_folder::{self, Flown};
use ofcore::controller::Mode;
use ofsim::exits::ExitStatus;
use ofsim::log::LogRow;
use ofsim::metrics::Summary;
use ofsim::provenance::Provenance;
use ofsim::scenario::Scenario;
use ofsim::sim::run;
use std::path::Path;

/// Fly with the true geometry (the simulator alone).
pub fn truth(sc: &Scenario) -> Result<Flown, CliError> {
    let mut rows = Vec::new();
    let summary = run(sc, Some(&mut rows));
    Ok(Flown {
        summary,
        rows,
        vision: Vec::new(),
        provenance: Provenance::of(sc),
        mcap: None,
    })
}

/// Fly with vision in the loop (the scenario's estimator and sensing).
pub fn vision(sc: &Scenario) -> Result<Flown, CliError> {
    let (mut rows, mut frames) = (Vec::new(), Vec::new());
    let (summary, layer) =
        ofloop::fly(sc, None, Some(&mut rows), Some(&mut frames)).map_err(CliError::refused)?;
    Ok(Flown {
        summary,
        rows,
        vision: frames,
        provenance: ofloop::provenance(sc, layer.estimator.as_ref()),
        mcap: None,
    })
}

/// Fly `sc` with and without the repulsion through `fly`, write both runs (`stem` and
/// `stem_off`), draw Fig. 5 (position, velocity, distance to each obstacle) and Fig. 6 (both
/// paths in 3-D with the spheres, and a zoom on the first obstacle), and judge: the repulsion
/// agrees with the paper when the vehicle collides without it, not with it, and lands.
pub fn check(
    sc: &Scenario,
    stem: &str,
    out: &Path,
    runs: &mut Vec<Summary>,
    fly: &dyn Fn(&Scenario) -> Result<Flown, CliError>,
) -> Result<Check, CliError> {
    let with = fly(sc)?;
    run_folder::write_into(&out.join(stem), &with, None)?;
    let mut off = sc.clone();
    off.controller.mode = Mode::Tracking;
    off.name = format!("{}_off", sc.name);
    let without = fly(&off)?;
    run_folder::write_into(&out.join(format!("{stem}_off")), &without, None)?;
    figures(sc, stem, out, &with.rows, &without.rows)?;
    let (s, w) = (with.summary, without.summary);
    let check = Check {
        what: format!("Fig. 5-6 {stem}"),
        paper: "obstacle avoided: leaves B_o, never returns, lands".into(),
        ours: describe(&s, &w),
        verdict: judge(&s, &w),
    };
    runs.push(s);
    runs.push(w);
    Ok(check)
}

/// Agrees when the repulsion turned a collision into a landing; not tested when there was no
/// collision to prevent.
fn judge(with: &Summary, without: &Summary) -> Verdict {
    let collided_without = without.exit == ExitStatus::Collision;
    if !collided_without {
        Verdict::NotTested
    } else if with.exit != ExitStatus::Collision && with.landed_safely() {
        Verdict::Agrees
    } else {
        Verdict::Disagrees
    }
}

fn describe(s: &Summary, w: &Summary) -> String {
    format!(
        "with the repulsion: {:?}, impact {}, entered B_o {}x, left {}x, {:.2} s inside, \
         closest {} (clearance {}); without: {:?}, closest {} (clearance {})",
        s.exit,
        fmt_opt(s.impact_speed_m_s, "m/s"),
        s.influence_entries,
        s.influence_exits,
        s.time_inside_influence_s,
        fmt_opt(s.min_obstacle_distance_m, "m"),
        fmt_opt(s.min_obstacle_clearance_m, "m"),
        w.exit,
        fmt_opt(w.min_obstacle_distance_m, "m"),
        fmt_opt(w.min_obstacle_clearance_m, "m"),
    )
}

/// Fig. 5 and Fig. 6 (with its zoom) of one scenario.
fn figures(
    sc: &Scenario,
    stem: &str,
    out: &Path,
    with: &[LogRow],
    without: &[LogRow],
) -> Result<(), CliError> {
    let mut panels = position_velocity_panels_both(with, without);
    panels.push(distance_panel(with, without, &sc.obstacles));
    plot::panels(
        &out.join(format!("fig5_{stem}")),
        &format!(
            "Fig. 5: tracking with obstacle avoidance ({stem}; dashed: without the repulsion)"
        ),
        &panels,
    )?;
    let scene = scene(sc, with, without);
    let stem6 = out.join(format!("fig6_{stem}_3d"));
    plot::trajectory_3d(
        &stem6,
        &format!("Fig. 6: 3-D trajectory and B_o ({stem})"),
        &scene,
        None,
    )?;
    if let Some(o) = sc.obstacles.first() {
        plot::trajectory_3d(
            &out.join(format!("fig6_{stem}_3d_zoom")),
            "Fig. 6 (zoom): the repulsive area",
            &scene,
            Some((o.position_ned_m, 1.2 * o.influence_radius_m)),
        )?;
    }
    Ok(())
}

/// Both paths, each obstacle's sphere of influence and body, the start and the target.
fn scene(sc: &Scenario, with: &[LogRow], without: &[LogRow]) -> Scene3d {
    let points = |rows: &[LogRow]| {
        rows.iter()
            .map(|r| [r.pos_ned_m.x, r.pos_ned_m.y, r.pos_ned_m.z])
            .collect()
    };
    let mut spheres = Vec::new();
    for (k, o) in sc.obstacles.iter().enumerate() {
        let n = k + 1;
        spheres.push(Sphere3d {
            name: format!("B_o {n} ({} m)", o.influence_radius_m),
            centre: o.position_ned_m,
            radius: o.influence_radius_m,
            color: GREY,
        });
        spheres.push(Sphere3d {
            name: format!("obstacle {n} ({} m)", o.collision_radius_m),
            centre: o.position_ned_m,
            radius: o.collision_radius_m,
            color: XYZ[0],
        });
    }
    Scene3d {
        paths: vec![
            Path3d {
                name: "with the repulsion".into(),
                points: points(with),
                color: XYZ[2],
                dash: Dash::Solid,
            },
            Path3d {
                name: "without".into(),
                points: points(without),
                color: XYZ[1],
                dash: Dash::Dashed,
            },
        ],
        spheres,
        start: sc.initial.position_ned_m,
        target: sc.target.position_ned_m,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;

    fn verdict_of(name: &str, edit: impl Fn(&mut Scenario)) -> Verdict {
        let p =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/scenarios/{name}.toml"));
        let mut sc = Scenario::load(&p, &[]).unwrap();
        edit(&mut sc);
        let mut off = sc.clone();
        off.controller.mode = Mode::Tracking;
        judge(&truth(&sc).unwrap().summary, &truth(&off).unwrap().summary)
    }

    #[test]
    fn a_scenario_agrees_only_when_the_repulsion_prevents_a_collision() {
        // Fig. 5-6's own start passes the obstacle either way: nothing to prevent.
        assert_eq!(verdict_of("avoidance", |_| ()), Verdict::NotTested);
        assert_eq!(verdict_of("avoidance_collision", |_| ()), Verdict::Agrees);
        // A repulsion too weak to matter lets the collision happen: the report must say no.
        let weak = |sc: &mut Scenario| sc.obstacles[0].k_o_m_s2 = 0.001;
        assert_eq!(verdict_of("avoidance_collision", weak), Verdict::Disagrees);
    }
}
