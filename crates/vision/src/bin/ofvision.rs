//! `ofvision`: fly a scenario with vision in the loop; record a frame sequence from a scenario.
//!
//! ```text
//! ofvision fly data/scenarios/vision_tracking.toml --out report/vision_tracking [--estimator lk]
//! ofvision record data/scenarios/seq_descent.toml --out data/sequences/descent --start-s 2 --frames 30
//! ofvision campaign data/scenarios/vision_tracking.toml --profiles nominal,frame_drop --runs 100
//! ```

use clap::{Parser, Subcommand};
use nalgebra::UnitQuaternion;
use ofsim::render::{true_affine, Renderer, Texture};
use ofsim::scenario::Scenario;
use ofvision::recorded::{Camera, FrameRow, SequenceWriter};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "ofvision",
    version,
    about = "Vision in the loop and recorded frames for ofuav"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Fly a scenario whose flow sensor is `vision`; write log.csv, summary.json and a figure.
    Fly {
        /// The scenario file.
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Estimator (default: the scenario's).
        #[arg(long)]
        estimator: Option<String>,
        /// Override a scenario value: KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Append a row to this report's summary.md table.
        #[arg(long)]
        append_summary: Option<PathBuf>,
    },
    /// Fly a campaign with vision in the loop: `ofsim campaign`'s random starts inside the
    /// field-of-view domain and its fault profiles, every run's frames rendered and estimated.
    Campaign {
        /// The scenario file (its flow sensor must be `vision`).
        scenario: PathBuf,
        /// Runs per profile (and per level).
        #[arg(long, default_value_t = 100)]
        runs: u64,
        /// Estimator (default: the scenario's).
        #[arg(long)]
        estimator: Option<String>,
        #[command(flatten)]
        campaign: ofsim::campaign::CampaignArgs,
    },
    /// Render the camera's section along a scenario's flight into a recorded-frame folder, with
    /// the ground truth of every frame pair.
    Record {
        /// The scenario file (its flight gives the poses).
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// First frame's time, s.
        #[arg(long, default_value_t = 0.0)]
        start_s: f64,
        /// Number of frames.
        #[arg(long, default_value_t = 30)]
        frames: usize,
        /// Sensor noise, gray levels.
        #[arg(long, default_value_t = 2.0)]
        pixel_noise: f64,
    },
}

/// Fly `sc` with vision, write its log, summary and figure into `out`: the summary, the
/// estimator's statistics and the wall time of the flight, s.
fn fly_and_write(
    sc: &Scenario,
    estimator: Option<&str>,
    out: &std::path::Path,
) -> Result<(ofsim::sim::Summary, ofvision::in_loop::InLoop, f64), String> {
    let mut rows = Vec::new();
    let t0 = std::time::Instant::now();
    let (s, est) = ofvision::in_loop::fly(sc, estimator, Some(&mut rows))?;
    let wall = t0.elapsed().as_secs_f64();
    ofsim::output::write_run(out, &rows, &s)?;
    let mut panels = ofsim::report::position_velocity_panels(&rows);
    let t: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
    panels.push(ofsim::plot::Panel {
        y_label: "flow w (1/s)".into(),
        x_label: "t (s)".into(),
        series: (0..3)
            .map(|i| ofsim::plot::Series {
                name: format!("w_{} from vision (filtered)", ["x", "y", "z"][i]),
                xs: t.clone(),
                ys: rows.iter().map(|r| r.w_used_ned_1_s[i]).collect(),
                color: ofsim::plot::XYZ[i],
            })
            .collect(),
    });
    ofsim::plot::panels(
        &out.join("vision_in_the_loop"),
        &format!("{}: vision in the loop ({})", sc.name, est.estimator.name()),
        &panels,
    )?;
    Ok((s, est, wall))
}

fn main() -> ExitCode {
    match real_main() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("ofvision: {e}");
            ExitCode::from(2)
        }
    }
}

fn real_main() -> Result<ExitCode, String> {
    match Cli::parse().cmd {
        Cmd::Fly {
            scenario,
            out,
            estimator,
            overrides: o,
            append_summary,
        } => {
            let sc = Scenario::load(&scenario, &ofsim::scenario::parse_set_args(&o)?)
                .map_err(|e| e.to_string())?;
            let (s, est, wall) = fly_and_write(&sc, estimator.as_deref(), &out)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
            );
            eprintln!(
                "ofvision: {} frames, {} failed, {:.2} ms per estimate; {:.1} s of flight in {wall:.2} s ({:.0}x real time); wrote {}",
                est.frames,
                est.failures,
                1e3 * est.estimate_s / est.frames.max(1) as f64,
                s.flight_time_s,
                s.flight_time_s / wall,
                out.display()
            );
            let landed = s.exit == ofsim::sim::ExitStatus::Landed
                && s.impact_speed_m_s.is_some_and(|v| v < 0.5);
            if let Some(md) = append_summary {
                let mut text =
                    std::fs::read_to_string(&md).map_err(|e| format!("{}: {e}", md.display()))?;
                let row = format!(
                    "| vision in the loop: {} ({}) | (not flown in the paper's simulation) | {:?}, impact {}, {} from the target{}; {} frames, {} failed, {:.2} ms per estimate, {:.0}x real time | {} |\n",
                    sc.name,
                    est.estimator.name(),
                    s.exit,
                    s.impact_speed_m_s.map_or("-".into(), |v| format!("{v:.3} m/s")),
                    s.landing_error_m.map_or("-".into(), |v| format!("{v:.2} m")),
                    s.min_obstacle_clearance_m
                        .map_or(String::new(), |c| format!(", obstacle clearance {c:.2} m")),
                    est.frames,
                    est.failures,
                    1e3 * est.estimate_s / est.frames.max(1) as f64,
                    s.flight_time_s / wall,
                    if landed { "yes" } else { "**no**" }
                );
                // Insert the row at the end of the table (before the first blank line after it).
                let at = text.find("\n\n").map_or(text.len(), |i| i + 1);
                let at = text[at..].find("\n\n").map_or(text.len(), |i| at + i + 1);
                text.insert_str(at, &row);
                ofsim::output::write_atomic(&md, text.as_bytes())
                    .map_err(|e| format!("{}: {e}", md.display()))?;
            }
            Ok(if landed {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Cmd::Campaign {
            scenario,
            runs,
            estimator,
            campaign:
                ofsim::campaign::CampaignArgs {
                    profiles,
                    level,
                    levels,
                    replay,
                    out,
                    quiet,
                },
        } => {
            use ofsim::campaign::{
                campaigns_with, profiles_named, report, run_scenario, write_json,
            };
            let sc = Scenario::load(&scenario, &[]).map_err(|e| e.to_string())?;
            if !matches!(sc.flow, ofsim::sensors::FlowSensorMode::Vision { .. }) {
                return Err(format!(
                    "{}: the flow sensor is not `vision` (`ofsim campaign` flies the others)",
                    scenario.display()
                ));
            }
            if let Some(name) = &estimator {
                ofvision::estimators::by_name(name)?;
            }
            let profiles = profiles_named(&profiles)?;
            if let Some(i) = replay {
                let p = profiles.first().ok_or("--replay needs one profile")?;
                let run_sc = run_scenario(&sc, p, level.unwrap_or(p.default_level), i);
                let dir =
                    out.unwrap_or_else(|| PathBuf::from(format!("runs/replay-{}-{i}", p.name)));
                let (s, _, _) = fly_and_write(&run_sc, estimator.as_deref(), &dir)?;
                println!(
                    "{}",
                    serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?
                );
                return Ok(ExitCode::SUCCESS);
            }
            // Runs in parallel, each estimator on one OpenCV thread.
            ofvision::set_opencv_threads(1).map_err(|e| e.to_string())?;
            let replay_prefix = format!(
                "ofvision campaign {}{}",
                scenario.display(),
                estimator
                    .as_ref()
                    .map_or(String::new(), |e| format!(" --estimator {e}"))
            );
            let rows = campaigns_with(
                &sc,
                &replay_prefix,
                &profiles,
                level,
                &levels,
                runs,
                !quiet,
                "ofvision",
                |run_sc| {
                    ofvision::in_loop::fly(run_sc, estimator.as_deref(), None)
                        .map_or_else(|e| ofsim::sim::Summary::refused(run_sc, &e), |(s, _)| s)
                },
            );
            print!("{}", report(&rows));
            if let Some(path) = out {
                write_json(&path, &rows)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Record {
            scenario,
            out,
            start_s,
            frames,
            pixel_noise,
        } => {
            let mut sc = Scenario::load(&scenario, &[]).map_err(|e| e.to_string())?;
            let frame_dt = 1.0 / sc.camera.rate_hz;
            sc.sim.log_every_s = frame_dt;
            sc.sim.stop_when_target_leaves_view = false;
            let mut rows = Vec::new();
            ofsim::sim::run(&sc, Some(&mut rows));
            let picked: Vec<_> = rows
                .iter()
                .filter(|r| r.t_s + 1e-9 >= start_s)
                .take(frames)
                .collect();
            if picked.len() < frames {
                return Err(format!(
                    "the flight gives only {} frames after {start_s} s",
                    picked.len()
                ));
            }
            let cam = sc.camera;
            let spheres = ofsim::scenario::obstacle_spheres(&sc.obstacles);
            let mut renderer = Renderer::new(
                cam,
                Texture::procedural(sc.seed),
                spheres,
                pixel_noise,
                sc.seed,
            );
            let camera = Camera {
                f_px: cam.f_px,
                width_px: cam.section_px,
                height_px: cam.section_px,
                cx_px: None,
                cy_px: None,
                section_px: cam.section_px,
                video: None,
            };
            let mut w = SequenceWriter::create(&out, &camera)?;
            let mut prev: Option<(UnitQuaternion<f64>, nalgebra::Vector3<f64>)> = None;
            for r in picked {
                let q = UnitQuaternion::from_euler_angles(r.rpy_rad.x, r.rpy_rad.y, r.rpy_rad.z);
                let img = renderer.render(&q, &r.pos_ned_m);
                let truth = prev.map(|(q0, p0)| true_affine(&cam, &q0, &p0, &q, &r.pos_ned_m));
                let qq = q.quaternion();
                // The body rate over the interval from the previous frame (what a gyro integrated
                // between frames gives, and what eq (28) derotates with); the first frame has none.
                let omega = match prev {
                    Some((q0, _)) => (q0.inverse() * q).scaled_axis() / frame_dt,
                    None => r.omega_body_rad_s,
                };
                w.push(
                    &img,
                    FrameRow {
                        frame: 0,
                        t_s: r.t_s,
                        p_rad_s: omega.x,
                        q_rad_s: omega.y,
                        r_rad_s: omega.z,
                        qw: qq.w,
                        qx: qq.i,
                        qy: qq.j,
                        qz: qq.k,
                        height_m: Some(-r.pos_ned_m.z),
                        a11: truth.map(|t| t.0[0][0]),
                        a12: truth.map(|t| t.0[0][1]),
                        a21: truth.map(|t| t.0[1][0]),
                        a22: truth.map(|t| t.0[1][1]),
                        bx_px: truth.map(|t| t.1[0]),
                        by_px: truth.map(|t| t.1[1]),
                        x_ned_m: Some(r.pos_ned_m.x),
                        y_ned_m: Some(r.pos_ned_m.y),
                        z_ned_m: Some(r.pos_ned_m.z),
                    },
                )?;
                prev = Some((q, r.pos_ned_m));
            }
            w.finish()?;
            eprintln!("ofvision: wrote {frames} frames to {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}
