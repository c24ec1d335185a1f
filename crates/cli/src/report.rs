//! The main job: fly the paper's scenarios, draw the paper's figures from our runs, and write a
//! summary that puts our figures beside the paper's statements.

use crate::exit::CliError;
use crate::plot::{self, Panel, Series, GREY, XYZ};
use crate::run_folder;
use ofcore::controller::Mode;
use ofio::output::write_atomic;
use ofsim::log::LogRow;
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;
use ofsim::sim::run;
use ofsim::sweep::{run_sweep, write_rows, Shard};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// One line of the summary table.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// Scenario / figure.
    pub what: String,
    /// The paper's statement.
    pub paper: String,
    /// Our figure.
    pub ours: String,
    /// Whether ours agrees.
    pub agrees: bool,
}

fn col(rows: &[LogRow], f: impl Fn(&LogRow) -> f64) -> Vec<f64> {
    rows.iter().map(f).collect()
}

fn xyz_panel(
    rows: &[LogRow],
    label: &str,
    names: [&str; 3],
    f: impl Fn(&LogRow) -> [f64; 3],
) -> Panel {
    let t = col(rows, |r| r.t_s);
    Panel {
        y_label: label.into(),
        x_label: "t (s)".into(),
        series: (0..3)
            .map(|i| Series {
                name: names[i].into(),
                xs: t.clone(),
                ys: rows.iter().map(|r| f(r)[i]).collect(),
                color: XYZ[i],
            })
            .collect(),
    }
}

/// Position and velocity panels (Fig. 4, 5, 12).
pub fn position_velocity_panels(rows: &[LogRow]) -> Vec<Panel> {
    vec![
        xyz_panel(
            rows,
            "position NED (m)",
            ["x north", "y east", "z down"],
            |r| [r.pos_ned_m.x, r.pos_ned_m.y, r.pos_ned_m.z],
        ),
        xyz_panel(rows, "velocity NED (m/s)", ["vx", "vy", "vz"], |r| {
            [r.vel_ned_m_s.x, r.vel_ned_m_s.y, r.vel_ned_m_s.z]
        }),
    ]
}

/// Fly one scenario with a log; write its run's files into `dir` (inside the report being
/// built).
pub fn fly_and_write(sc: &Scenario, dir: &Path) -> Result<(Summary, Vec<LogRow>), CliError> {
    let mut rows = Vec::new();
    let s = run(sc, Some(&mut rows));
    run_folder::write_into(dir, &rows, &[], &s, None)?;
    Ok((s, rows))
}

fn fmt_opt(x: Option<f64>, unit: &str) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.3} {unit}"))
}

/// The slowest attitude natural frequency that lands every seed of `sc`, with every faster one
/// of `omegas` (and the table, slowest first).
pub fn attitude_sweep(
    sc: &Scenario,
    omegas: &[f64],
    seeds: &[u64],
) -> (Option<f64>, Vec<(f64, usize)>) {
    use rayon::prelude::*;
    let mut sorted = omegas.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    let table: Vec<(f64, usize)> = sorted
        .iter()
        .map(|&w| {
            let landed = seeds
                .par_iter()
                .filter(|&&seed| {
                    let mut s = sc.clone();
                    s.seed = seed;
                    s.controller.attitude_response.omega_n_rad_s = w;
                    run(&s, None).landed_safely()
                })
                .count();
            (w, landed)
        })
        .collect();
    // The slowest omega from which every faster one in the list lands all seeds.
    let mut slowest = None;
    for (w, n) in table.iter().rev() {
        if *n == seeds.len() {
            slowest = Some(*w);
        } else {
            break;
        }
    }
    (slowest, table)
}

/// Write the report into `out` (a folder being built) from the scenario files in `scenarios`.
pub fn report(scenarios: &Path, out: &Path, progress: bool) -> Result<Vec<Check>, CliError> {
    let load = |name: &str| Scenario::load(&scenarios.join(format!("{name}.toml")), &[]);
    let mut runs = Vec::new();
    let mut checks = vec![fig4(&load("tracking")?, out, &mut runs)?];
    for (name, figs) in [("avoidance", true), ("avoidance_on_path", false)] {
        checks.push(fig5_6(&load(name)?, name, figs, out, &mut runs)?);
    }
    checks.push(fig7(&load("noisy_tracking")?, out, &mut runs)?);
    checks.push(fig11_12(&load("constant_flow")?, out, &mut runs)?);
    checks.push(fig8(&load("fov_domain")?, out, progress)?);
    checks.push(attitude_check(&load("noisy_tracking")?));
    for name in ["vision_tracking", "vision_avoidance"] {
        checks.push(vision_check(&load(name)?, &out.join(name))?);
    }
    write_summary(out, &checks, &runs)?;
    Ok(checks)
}

/// Fig. 4: tracking.
fn fig4(sc: &Scenario, out: &Path, runs: &mut Vec<Summary>) -> Result<Check, CliError> {
    let (s, rows) = fly_and_write(sc, &out.join("tracking"))?;
    plot::panels(
        &out.join("fig4_tracking"),
        "Fig. 4: target tracking, xi(0) = [20; 20; -20]",
        &position_velocity_panels(&rows),
    )?;
    let check = Check {
        what: "Fig. 4 tracking".into(),
        paper: "lands at the target, impact under 0.5 m/s".into(),
        ours: format!(
            "{:?}: impact {}, {} from the target, {:.1} s",
            s.exit,
            fmt_opt(s.impact_speed_m_s, "m/s"),
            fmt_opt(s.landing_error_m, "m"),
            s.flight_time_s
        ),
        agrees: s.landed_safely(),
    };
    runs.push(s);
    Ok(check)
}

/// Fig. 5-6: avoidance, the scenario also flown without the repulsion on the same start.
fn fig5_6(
    sc: &Scenario,
    name: &str,
    figs: bool,
    out: &Path,
    runs: &mut Vec<Summary>,
) -> Result<Check, CliError> {
    let (s, rows) = fly_and_write(sc, &out.join(name))?;
    let mut without = sc.clone();
    without.controller.mode = Mode::Tracking;
    without.name = format!("{name}_off");
    let (w, _) = fly_and_write(&without, &out.join(&without.name))?;
    let stem = if figs {
        "fig5_avoidance".to_owned()
    } else {
        format!("fig5_{name}")
    };
    plot::panels(
        &out.join(&stem),
        &format!("Fig. 5: tracking with obstacle avoidance ({name})"),
        &position_velocity_panels(&rows),
    )?;
    let path: Vec<[f64; 3]> = rows
        .iter()
        .map(|r| [r.pos_ned_m.x, r.pos_ned_m.y, r.pos_ned_m.z])
        .collect();
    let spheres: Vec<([f64; 3], f64)> = sc
        .obstacles
        .iter()
        .map(|o| (o.position_ned_m, o.influence_radius_m))
        .collect();
    let stem6 = if figs {
        "fig6_avoidance_3d".to_owned()
    } else {
        format!("fig6_{name}_3d")
    };
    plot::trajectory_3d(
        &out.join(&stem6),
        &format!("Fig. 6: 3-D trajectory and B_o ({name})"),
        &path,
        &spheres,
        None,
    )?;
    plot::trajectory_3d(
        &out.join(format!("{stem6}_zoom")),
        "Fig. 6 (zoom): the repulsive area",
        &path,
        &spheres,
        Some(1.5),
    )?;
    let check = Check {
        what: format!("Fig. 5-6 {name}"),
        paper: "obstacle avoided: leaves B_o, never returns, lands".into(),
        ours: format!(
            "{:?}, impact {}; entered B_o {}x, left {}x, {:.2} s inside; closest {} (without repulsion: {}, {:.2} s inside)",
            s.exit,
            fmt_opt(s.impact_speed_m_s, "m/s"),
            s.influence_entries,
            s.influence_exits,
            s.time_inside_influence_s,
            fmt_opt(s.min_obstacle_distance_m, "m"),
            fmt_opt(w.min_obstacle_distance_m, "m"),
            w.time_inside_influence_s
        ),
        agrees: s.landed_safely()
            && s.influence_entries <= 1
            && s.influence_exits == s.influence_entries
            && s.min_obstacle_distance_m > w.min_obstacle_distance_m,
    };
    runs.push(s);
    runs.push(w);
    Ok(check)
}

/// Fig. 7: noisy flow, and 16 seeds of it.
fn fig7(sc: &Scenario, out: &Path, runs: &mut Vec<Summary>) -> Result<Check, CliError> {
    let (s, rows) = fly_and_write(sc, &out.join("noisy_tracking"))?;
    let mut panels = position_velocity_panels(&rows);
    let t = col(&rows, |r| r.t_s);
    panels.push(Panel {
        y_label: "flow w_x (1/s)".into(),
        x_label: "t (s)".into(),
        series: vec![
            Series {
                name: "w* eq (28), raw".into(),
                xs: t.clone(),
                ys: col(&rows, |r| r.w_raw_ned_1_s.map_or(f64::NAN, |w| w.x)),
                color: RGBA_GREY,
            },
            Series {
                name: "filtered (used)".into(),
                xs: t.clone(),
                ys: col(&rows, |r| r.w_used_ned_1_s.x),
                color: XYZ[2],
            },
            Series {
                name: "true -v/d".into(),
                xs: t,
                ys: col(&rows, |r| r.w_true_ned_1_s.x),
                color: XYZ[0],
            },
        ],
    });
    plot::panels(
        &out.join("fig7_noisy_tracking"),
        "Fig. 7: tracking with noisy w (Table I, EVA), xi(0) = [4; 4; -20]",
        &panels,
    )?;
    let seeds: Vec<u64> = (1..=16).collect();
    let landed = seeds
        .iter()
        .filter(|&&seed| {
            let mut x = sc.clone();
            x.seed = seed;
            run(&x, None).landed_safely()
        })
        .count();
    let check = Check {
        what: "Fig. 7 noisy flow".into(),
        paper: "tracking correctly realised with noise".into(),
        ours: format!(
            "seed {}: {:?}, impact {}; {landed}/{} seeds land under 0.5 m/s",
            sc.seed,
            s.exit,
            fmt_opt(s.impact_speed_m_s, "m/s"),
            seeds.len()
        ),
        agrees: landed == seeds.len(),
    };
    runs.push(s);
    Ok(check)
}

/// Fig. 11-12: constant flow.
fn fig11_12(sc: &Scenario, out: &Path, runs: &mut Vec<Summary>) -> Result<Check, CliError> {
    let (s, rows) = fly_and_write(sc, &out.join("constant_flow"))?;
    let t = col(&rows, |r| r.t_s);
    let reference = -f64::from(sc.controller.params.constant_flow.flow_ref_x_1_s);
    plot::panels(
        &out.join("fig11_constant_flow"),
        "Fig. 11: constant optical flow in x, alpha = 0.15",
        &[Panel {
            y_label: "w_x (1/s)".into(),
            x_label: "t (s)".into(),
            series: vec![
                Series {
                    name: "w_x used".into(),
                    xs: t.clone(),
                    ys: col(&rows, |r| r.w_used_ned_1_s.x),
                    color: XYZ[2],
                },
                Series {
                    name: "reference -alpha".into(),
                    xs: t.clone(),
                    ys: vec![reference; t.len()],
                    color: GREY,
                },
            ],
        }],
    )?;
    plot::panels(
        &out.join("fig12_constant_flow_velocity"),
        "Fig. 12: velocity in the constant-flow flight",
        &position_velocity_panels(&rows)[1..],
    )?;
    let tail: Vec<&LogRow> = rows
        .iter()
        .filter(|r| r.t_s > sc.sim.t_max_s - 20.0)
        .collect();
    let wx_err = tail
        .iter()
        .map(|r| (r.w_used_ned_1_s.x - reference).abs())
        .fold(0.0, f64::max);
    let vx: Vec<f64> = tail.iter().map(|r| r.vel_ned_m_s.x).collect();
    let vx_spread = vx.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - vx.iter().copied().fold(f64::INFINITY, f64::min);
    let check = Check {
        what: "Fig. 11-12 constant flow".into(),
        paper: "w_x reaches its reference; the velocity becomes constant".into(),
        ours: format!(
            "last 20 s: |w_x + 0.15| <= {wx_err:.4} 1/s, v_x = {:.3} m/s (spread {vx_spread:.4} m/s)",
            vx.last().copied().unwrap_or(f64::NAN)
        ),
        agrees: wx_err < 0.005 && vx_spread < 0.05,
    };
    runs.push(s);
    Ok(check)
}

/// Fig. 8: the field-of-view domain.
fn fig8(sc: &Scenario, out: &Path, progress: bool) -> Result<Check, CliError> {
    let spec = sc
        .sweep
        .ok_or_else(|| CliError::refused("fov_domain.toml has no [sweep]"))?;
    let t0 = std::time::Instant::now();
    let bar = crate::progress::bar(spec.len() as u64, "Fig. 8 sweep", progress);
    let rows = run_sweep(sc, &spec, Shard::ALL, &|| bar.inc(1));
    bar.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    write_rows(&out.join("fov_domain.csv"), &rows).map_err(CliError::output)?;
    let pts: Vec<(f64, f64, bool)> = rows
        .iter()
        .map(|r| (r.x0_ned_m, r.y0_ned_m, r.in_domain()))
        .collect();
    plot::fov_domain(
        &out.join("fig8_fov_domain"),
        "Fig. 8: starts at 20 m keeping the target in view",
        &pts,
    )?;
    let inside = rows.iter().filter(|r| r.in_domain()).count();
    let paper_start_in = rows
        .iter()
        .find(|r| (r.x0_ned_m - 20.0).abs() < 1e-9 && (r.y0_ned_m - 20.0).abs() < 1e-9)
        .map(|r| r.in_domain());
    let far_out = rows
        .iter()
        .filter(|r| r.x0_ned_m.abs() >= 40.0 && r.y0_ned_m.abs() >= 40.0)
        .all(|r| !r.in_domain());
    let check = Check {
        what: "Fig. 8 field-of-view domain".into(),
        paper: "a bounded domain of starts keeps the target in view".into(),
        ours: format!(
            "{inside}/{} starts at 20 m keep it in view and land ({secs:.1} s for the sweep); [20; 20] inside: {}; far corners outside: {far_out}",
            rows.len(),
            paper_start_in.map_or("not in grid".into(), |b| b.to_string())
        ),
        agrees: inside > 0 && inside < rows.len() && far_out,
    };
    Ok(check)
}

/// The attitude loop's speed (GUIDE: the slowest that still lands, with a margin).
fn attitude_check(noisy: &Scenario) -> Check {
    let omegas = [6.0, 7.0, 8.0, 9.0, 10.0, 12.0, 14.0];
    let seeds: Vec<u64> = (1..=16).collect();
    let (slowest, table) = attitude_sweep(noisy, &omegas, &seeds);
    let ours = noisy.controller.attitude_response.omega_n_rad_s;
    let check = Check {
        what: "attitude loop (23)".into(),
        paper: "k1 = 3, k2 = 960 (unusable: a 960 s time constant)".into(),
        ours: format!(
            "noisy scenario, seeds landed per omega_n: {}; slowest landing all {}: {}; ours {ours} rad/s",
            table.iter().map(|(w, n)| format!("{w}:{n}")).collect::<Vec<_>>().join(" "),
            seeds.len(),
            slowest.map_or("none".into(), |w| format!("{w} rad/s (margin {:.2})", ours / w))
        ),
        agrees: slowest.is_some_and(|w| ours >= w),
    };
    check
}

/// `summary.md` and `summary.json` of the report.
fn write_summary(out: &Path, checks: &[Check], runs: &[Summary]) -> Result<(), CliError> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# ofuav report: the paper's scenarios on the rigid-body RMAX\n"
    );
    let _ = writeln!(
        md,
        "| scenario | the paper says | we measured | agrees |\n|---|---|---|---|"
    );
    for c in checks {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            c.what,
            c.paper,
            c.ours,
            if c.agrees { "yes" } else { "**no**" }
        );
    }
    let _ = writeln!(
        md,
        "\nFigures: fig4_tracking, fig5_avoidance(_on_path), fig6_avoidance(_on_path)_3d(_zoom), fig7_noisy_tracking, fig8_fov_domain, fig11_constant_flow, fig12_constant_flow_velocity (.png and .svg); vision_*/vision_in_the_loop. Each run's log.csv and summary.json are in its folder."
    );
    write_atomic(&out.join("summary.md"), md.as_bytes())?;
    let json = serde_json::to_vec_pretty(&serde_json::json!({ "checks": checks, "runs": runs }))
        .map_err(CliError::output)?;
    write_atomic(&out.join("summary.json"), &json)?;
    Ok(())
}

/// The figure of a vision flight: position, velocity and the flow from vision.
pub fn vision_figure(scenario: &str, estimator: &str, rows: &[LogRow]) -> run_folder::Figure {
    let mut panels = position_velocity_panels(rows);
    let t: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
    panels.push(Panel {
        y_label: "flow w (1/s)".into(),
        x_label: "t (s)".into(),
        series: (0..3)
            .map(|i| Series {
                name: format!("w_{} from vision (filtered)", ["x", "y", "z"][i]),
                xs: t.clone(),
                ys: rows.iter().map(|r| r.w_used_ned_1_s[i]).collect(),
                color: XYZ[i],
            })
            .collect(),
    });
    run_folder::Figure {
        stem: "vision_in_the_loop",
        title: format!("{scenario}: vision in the loop ({estimator})"),
        panels,
    }
}

/// A vision flight of the report: flown with its scenario's estimator, written into `dir`, and
/// its line of the summary.
fn vision_check(sc: &Scenario, dir: &Path) -> Result<Check, CliError> {
    let (mut rows, mut vision) = (Vec::new(), Vec::new());
    let t0 = std::time::Instant::now();
    let (s, est) =
        ofloop::fly(sc, None, Some(&mut rows), Some(&mut vision)).map_err(CliError::refused)?;
    let wall = t0.elapsed().as_secs_f64();
    let figure = vision_figure(&sc.name, est.estimator.name(), &rows);
    run_folder::write_into(dir, &rows, &vision, &s, Some(&figure))?;
    Ok(Check {
        what: format!("vision in the loop: {} ({})", sc.name, est.estimator.name()),
        paper: "(not flown in the paper's simulation)".into(),
        ours: format!(
            "{:?}, impact {}, {} from the target{}; {} frames, {} failed, {:.2} ms per estimate, {:.0}x real time",
            s.exit,
            s.impact_speed_m_s.map_or("-".into(), |v| format!("{v:.3} m/s")),
            s.landing_error_m.map_or("-".into(), |v| format!("{v:.2} m")),
            s.min_obstacle_clearance_m
                .map_or(String::new(), |c| format!(", obstacle clearance {c:.2} m")),
            est.frames,
            est.failures,
            est.ms_per_estimate(),
            s.flight_time_s / wall,
        ),
        agrees: s.landed_safely(),
    })
}

const RGBA_GREY: plotters::style::RGBColor = plotters::style::RGBColor(0xb0, 0xb0, 0xb0);
