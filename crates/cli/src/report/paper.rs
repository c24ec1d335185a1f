//! The paper's figures flown on our RMAX: Fig. 4 (tracking), Fig. 7 (noisy flow and 16 seeds
//! of it), Fig. 11-12 (constant flow), Fig. 8 (the field-of-view domain) and the attitude
//! loop's speed.

use super::panels::{col, position_velocity_panels};
use super::{fly_and_write, fmt_opt, verdict, Check};
use crate::exit::CliError;
use crate::plot::{self, Band, Panel, Series, GREY, XYZ};
use ofsim::log::LogRow;
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;
use ofsim::sim::run;
use ofsim::sweep::{run_sweep, write_rows, Shard};
use std::path::Path;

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

/// Fig. 4: tracking.
pub(super) fn fig4(sc: &Scenario, out: &Path, runs: &mut Vec<Summary>) -> Result<Check, CliError> {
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
        verdict: verdict(s.landed_safely()),
    };
    runs.push(s);
    Ok(check)
}

/// Fig. 7: noisy flow, and 16 seeds of it (their envelope shaded on the position panel).
pub(super) fn fig7(sc: &Scenario, out: &Path, runs: &mut Vec<Summary>) -> Result<Check, CliError> {
    let (s, rows) = fly_and_write(sc, &out.join("noisy_tracking"))?;
    let seeds: Vec<u64> = (1..=16).collect();
    let flights: Vec<(Summary, Vec<LogRow>)> = seeds
        .iter()
        .map(|&seed| {
            let mut x = sc.clone();
            x.seed = seed;
            let mut log = Vec::new();
            (run(&x, Some(&mut log)), log)
        })
        .collect();
    let landed = flights.iter().filter(|(f, _)| f.landed_safely()).count();
    let logs: Vec<&[LogRow]> = flights.iter().map(|(_, l)| l.as_slice()).collect();
    let mut panels = position_velocity_panels(&rows);
    panels[0].bands = (0..3)
        .map(|i| envelope(&logs, &format!("16 seeds' {}", ["x", "y", "z"][i]), i))
        .collect();
    panels.push(flow_panel(&rows));
    plot::panels(
        &out.join("fig7_noisy_tracking"),
        "Fig. 7: tracking with noisy w (Table I, EVA), xi(0) = [4; 4; -20]",
        &panels,
    )?;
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
        verdict: verdict(landed == seeds.len()),
    };
    runs.push(s);
    Ok(check)
}

/// The flow panel of Fig. 7: eq (28)'s raw measurement, the filtered flow the law uses, and the
/// truth.
fn flow_panel(rows: &[LogRow]) -> Panel {
    let t = col(rows, |r| r.t_s);
    Panel::new(
        "flow w_x (1/s)",
        "t (s)",
        vec![
            Series::line(
                "w* eq (28), raw",
                t.clone(),
                col(rows, |r| r.w_raw_ned_1_s.map_or(f64::NAN, |w| w.x)),
                RGBA_GREY,
            ),
            Series::line(
                "filtered (used)",
                t.clone(),
                col(rows, |r| r.w_used_ned_1_s.x),
                XYZ[2],
            ),
            Series::line("true -v/d", t, col(rows, |r| r.w_true_ned_1_s.x), XYZ[0]),
        ],
    )
}

/// The band between the least and the greatest position component `axis` over `logs` at each
/// logged time (the logs share their time base; a flight that has ended no longer counts).
fn envelope(logs: &[&[LogRow]], name: &str, axis: usize) -> Band {
    let longest = logs.iter().copied().max_by_key(|l| l.len()).unwrap_or(&[]);
    let mut band = Band {
        name: name.into(),
        xs: col(longest, |r| r.t_s),
        lo: Vec::with_capacity(longest.len()),
        hi: Vec::with_capacity(longest.len()),
        color: XYZ[axis],
    };
    for k in 0..longest.len() {
        let at = logs
            .iter()
            .filter_map(|l| l.get(k))
            .map(|r| r.pos_ned_m[axis]);
        let (lo, hi) = at.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        band.lo.push(lo);
        band.hi.push(hi);
    }
    band
}

/// Fig. 11-12: constant flow.
pub(super) fn fig11_12(
    sc: &Scenario,
    out: &Path,
    runs: &mut Vec<Summary>,
) -> Result<Check, CliError> {
    let (s, rows) = fly_and_write(sc, &out.join("constant_flow"))?;
    let t = col(&rows, |r| r.t_s);
    let reference = -f64::from(sc.controller.params.constant_flow.flow_ref_x_1_s);
    plot::panels(
        &out.join("fig11_constant_flow"),
        "Fig. 11: constant optical flow in x, alpha = 0.15",
        &[Panel::new(
            "w_x (1/s)",
            "t (s)",
            vec![
                Series::line(
                    "w_x used",
                    t.clone(),
                    col(&rows, |r| r.w_used_ned_1_s.x),
                    XYZ[2],
                ),
                Series::line(
                    "reference -alpha",
                    t.clone(),
                    vec![reference; t.len()],
                    GREY,
                )
                .dashed(),
            ],
        )],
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
        verdict: verdict(wx_err < 0.005 && vx_spread < 0.05),
    };
    runs.push(s);
    Ok(check)
}

/// Fig. 8: the field-of-view domain.
pub(super) fn fig8(sc: &Scenario, out: &Path, progress: bool) -> Result<Check, CliError> {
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
        verdict: verdict(inside > 0 && inside < rows.len() && far_out),
    };
    Ok(check)
}

/// The attitude loop's speed (GUIDE: the slowest that still lands, with a margin).
pub(super) fn attitude_check(noisy: &Scenario) -> Check {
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
        verdict: verdict(slowest.is_some_and(|w| ours >= w)),
    };
    check
}

const RGBA_GREY: plotters::style::RGBColor = plotters::style::RGBColor(0xb0, 0xb0, 0xb0);
