//! Vision in the loop: the flow (and, where the scenario says so, the target and the
//! obstacles) measured in rendered frames by `ofvision`, and the figure of such a flight.

use super::panels::position_velocity_panels;
use super::{fmt_opt, verdict, Check};
use crate::exit::CliError;
use crate::plot::{Panel, Series, XYZ};
use crate::run_folder;
use ofsim::log::LogRow;
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;
use std::path::Path;

/// The figure of a vision flight: position, velocity, and the flow the law flew on (from
/// vision, filtered; the controller logs 0 while it has none) against the true `-v/d`
/// (dashed).
pub fn vision_figure(scenario: &str, estimator: &str, rows: &[LogRow]) -> run_folder::Figure {
    let mut panels = position_velocity_panels(rows);
    let t: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
    let axis = ["x", "y", "z"];
    let used = |i: usize| rows.iter().map(|r| r.w_used_ned_1_s[i]).collect();
    let truth = |i: usize| rows.iter().map(|r| r.w_true_ned_1_s[i]).collect();
    let mut series = Vec::new();
    for (i, name) in axis.iter().enumerate() {
        series.push(Series::line(
            format!("w_{name} used (vision, filtered; 0: none)"),
            t.clone(),
            used(i),
            XYZ[i],
        ));
    }
    for (i, name) in axis.iter().enumerate() {
        series.push(
            Series::line(format!("w_{name} true -v/d"), t.clone(), truth(i), XYZ[i]).dashed(),
        );
    }
    panels.push(Panel::new("flow w (1/s)", "t (s)", series));
    run_folder::Figure {
        stem: "vision_in_the_loop",
        title: format!("{scenario}: vision in the loop ({estimator})"),
        panels,
    }
}

/// A vision flight of the report: flown with its scenario's estimator and sensing, written
/// into `dir` (with its vision.csv), and its line of the summary.
pub fn check(sc: &Scenario, dir: &Path, runs: &mut Vec<Summary>) -> Result<Check, CliError> {
    let (mut rows, mut frames) = (Vec::new(), Vec::new());
    let t0 = std::time::Instant::now();
    let (s, layer) =
        ofloop::fly(sc, None, Some(&mut rows), Some(&mut frames)).map_err(CliError::refused)?;
    let wall = t0.elapsed().as_secs_f64();
    let figure = vision_figure(&sc.name, layer.estimator.name(), &rows);
    let run = run_folder::Flown {
        summary: s,
        rows,
        vision: frames,
        provenance: ofloop::provenance(sc, layer.estimator.as_ref()),
        mcap: None,
    };
    run_folder::write_into(dir, &run, Some(&figure))?;
    let s = run.summary;
    let target = s.vision.as_ref().map_or(String::new(), |v| {
        if v.target_frames == 0 {
            return String::new();
        }
        format!(
            "; target found in {}/{} frames, bearing error median {} p99 {}",
            v.target_found,
            v.target_frames,
            sci(v.target_error_median_rad, "rad"),
            sci(v.target_error_p99_rad, "rad"),
        )
    });
    let check = Check {
        what: format!(
            "vision in the loop: {} ({}; sensing: {})",
            sc.name,
            layer.estimator.name(),
            sensing_words(sc)
        ),
        paper: "(not flown in the paper's simulation)".into(),
        ours: format!(
            "{:?}, impact {}, {} from the target{}; {} frames, {} flow estimate{} refused, \
             {:.2} ms per estimate, {:.2} ms a frame rendered{target}; {} real time",
            s.exit,
            fmt_opt(s.impact_speed_m_s, "m/s"),
            fmt_opt(s.landing_error_m, "m"),
            s.min_obstacle_clearance_m
                .map_or(String::new(), |c| format!(", obstacle clearance {c:.2} m")),
            layer.frames,
            layer.failures,
            if layer.failures == 1 { "" } else { "s" },
            layer.ms_per_estimate(),
            layer.ms_per_frame_fetched(),
            crate::progress::real_time(s.flight_time_s, wall),
        ),
        verdict: verdict(s.landed_safely()),
    };
    runs.push(s);
    Ok(check)
}

/// "flow, target, obstacles from vision" or the like.
fn sensing_words(sc: &Scenario) -> String {
    let s = &sc.sensing;
    format!(
        "flow from vision, target from {:?}, obstacles from {:?}",
        s.target, s.obstacles
    )
    .to_lowercase()
}

/// A small number in scientific notation, or "-".
fn sci(x: Option<f64>, unit: &str) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.1e} {unit}"))
}
