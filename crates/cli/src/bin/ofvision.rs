//! `ofvision`: fly a scenario with vision in the loop; fly campaigns with it; record a frame
//! sequence from a scenario.
//!
//! ```text
//! ofvision fly data/scenarios/vision_tracking.toml --out report/vision_tracking [--estimator lk]
//! ofvision record data/scenarios/seq_descent.toml --out data/sequences/descent --start-s 2 --frames 30
//! ofvision campaign data/scenarios/vision_tracking.toml --profiles nominal,frame_drop --runs 100
//! ofvision import-ulog flight.ulg --out frames.csv --rate-hz 30
//! ofvision replay-ulog data/scenarios/seq_descent.toml flight.ulg --out my_replay --start-s 20 --frames 250
//! ```
//!
//! Exit codes: 0 success, 1 the run failed (no safe landing), 2 refused input, 3 an output that
//! could not be written.

use clap::{Parser, Subcommand};
use ofcli::args::{load, profiles, CampaignArgs};
use ofcli::exit::{main_with, CliError, Outcome};
use ofcli::report::vision_figure;
use ofcli::run_folder;
use ofio::output::StagedDir;
use ofloop::record::{record, Recording};
use ofloop::ulog::{FrameTimes, Replay};
use ofsim::campaign::{run_scenario, Plan};
use ofsim::metrics::Summary;
use ofsim::scenario::Scenario;
use ofvision::EstimatorKind;
use std::path::{Path, PathBuf};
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
        estimator: Option<EstimatorKind>,
        /// Override a scenario value: KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// What measures each input: `vision`, `truth`, or a list like
        /// `flow=vision,target=vision,obstacles=truth` (overrides the scenario's).
        #[arg(long)]
        sensing: Option<String>,
        /// Also write the flight as `flight.mcap` (Foxglove: pose, velocity, flow, setpoints,
        /// the target's bearing, the estimator's figures and every camera frame).
        #[arg(long)]
        mcap: bool,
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
        estimator: Option<EstimatorKind>,
        /// What measures each input (as `fly --sensing`).
        #[arg(long)]
        sensing: Option<String>,
        #[command(flatten)]
        campaign: CampaignArgs,
    },
    /// Render the camera's section along a scenario's flight into a recorded-frame folder, with
    /// the ground truth of every frame pair.
    Record {
        /// The scenario file (its flight gives the poses).
        scenario: PathBuf,
        /// Output folder (replaced whole).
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
        /// Also write the recording as `recording.mcap` (Foxglove) into the folder.
        #[arg(long)]
        mcap: bool,
    },
    /// A PX4 flight log (ULog) as the recorded-frame CSV: the gyro averaged over each frame
    /// interval, the attitude and position at each frame, at a rate or at given frame times.
    ImportUlog {
        /// The log (`.ulg`).
        log: PathBuf,
        /// The CSV written (frames.csv of a recorded folder).
        #[arg(long)]
        out: PathBuf,
        /// Frames per second (unless --frame-times).
        #[arg(long, default_value_t = 25.0)]
        rate_hz: f64,
        /// The first frame, s after the log's IMU and attitude both begin.
        #[arg(long, default_value_t = 0.0)]
        start_s: f64,
        /// Frames (default: to the log's end).
        #[arg(long)]
        frames: Option<usize>,
        /// A file of frame timestamps, one per line, us in the log's clock (a video's).
        #[arg(long, conflicts_with_all = ["rate_hz", "start_s", "frames"])]
        frame_times: Option<PathBuf>,
        /// Also write the samples used (gyro.csv, attitude.csv, position.csv) into this folder.
        #[arg(long)]
        samples: Option<PathBuf>,
    },
    /// Render a PX4 flight log's motion over the simulator's ground into a recorded-frame
    /// folder: the log's own gyro and attitude, the true A|b of every pair.
    ReplayUlog {
        /// The scenario whose camera, ground texture and seed are used.
        scenario: PathBuf,
        /// The log (`.ulg`).
        log: PathBuf,
        /// Output folder (replaced whole).
        #[arg(long)]
        out: PathBuf,
        /// The first frame, s after the log's IMU and attitude both begin.
        #[arg(long, default_value_t = 0.0)]
        start_s: f64,
        /// Frames (default: to the log's end).
        #[arg(long)]
        frames: Option<usize>,
        /// The window's lowest point is lifted to this height over the ground, m.
        #[arg(long, default_value_t = 2.0)]
        min_height_m: f64,
        /// Sensor noise, gray levels.
        #[arg(long, default_value_t = 2.0)]
        pixel_noise: f64,
        /// Also write the replay as `recording.mcap` (Foxglove) into the folder.
        #[arg(long)]
        mcap: bool,
    },
    /// Read an OpenCV or ROS calibration YAML and print its camera as the TOML of a
    /// scenario's `[camera]` (with `[camera.lens]`) or a recording's `camera.toml` `[lens]`.
    Calibration {
        /// The calibration file.
        file: PathBuf,
    },
}

fn main() -> ExitCode {
    main_with("ofvision", || match Cli::parse().cmd {
        Cmd::Fly {
            scenario,
            out,
            estimator,
            mut overrides,
            sensing,
            mcap,
        } => {
            if let Some(spec) = &sensing {
                overrides.extend(ofcli::args::sensing_overrides(spec)?);
            }
            fly(
                &vision_scenario(&scenario, &overrides)?,
                estimator,
                &out,
                mcap,
            )
        }
        Cmd::Campaign {
            scenario,
            runs,
            estimator,
            sensing,
            mut campaign,
        } => {
            if let Some(spec) = &sensing {
                campaign
                    .overrides
                    .extend(ofcli::args::sensing_overrides(spec)?);
            }
            run_campaign(&scenario, runs, estimator, &campaign)
        }
        Cmd::Record {
            scenario,
            out,
            start_s,
            frames,
            pixel_noise,
            mcap,
        } => {
            let rec = Recording {
                start_s,
                frames,
                pixel_noise,
            };
            record_into(&load(&scenario, &[])?, &rec, &out, mcap)
        }
        Cmd::ImportUlog {
            log,
            out,
            rate_hz,
            start_s,
            frames,
            frame_times,
            samples,
        } => {
            let times = match frame_times {
                Some(p) => FrameTimes::Given(ofcli::ulog::read_frame_times(&p)?),
                None => FrameTimes::Rate {
                    rate_hz,
                    start_s,
                    frames,
                },
            };
            ofcli::ulog::import(&log, &times, &out, samples.as_deref())?;
            Ok(Outcome::Success)
        }
        Cmd::ReplayUlog {
            scenario,
            log,
            out,
            start_s,
            frames,
            min_height_m,
            pixel_noise,
            mcap,
        } => {
            let rep = Replay {
                start_s,
                frames,
                min_height_m,
                pixel_noise,
            };
            ofcli::ulog::replay(&load(&scenario, &[])?, &log, &rep, &out, mcap)?;
            Ok(Outcome::Success)
        }
        Cmd::Calibration { file } => {
            let c = ofvision::calibration::read_calibration(&file).map_err(CliError::refused)?;
            print!(
                "{}",
                ofcli::calibration_toml(&c).map_err(CliError::refused)?
            );
            Ok(Outcome::Success)
        }
    })
}

/// A scenario that measures something from frames, with an estimator ofvision has.
fn vision_scenario(path: &Path, set: &[String]) -> Result<Scenario, CliError> {
    Ok(ofloop::load(path, &ofsim::scenario::parse_set_args(set)?)?)
}

/// Fly `sc` with vision into `out`; print its summary and the estimator's figures.
fn fly(
    sc: &Scenario,
    estimator: Option<EstimatorKind>,
    out: &Path,
    mcap: bool,
) -> Result<Outcome, CliError> {
    // One OpenCV thread: a section of 200 x 200 px is too small to share (the thread pool's
    // wake-ups cost more than they save).
    ofvision::set_opencv_threads(1).map_err(CliError::refused)?;
    let t0 = std::time::Instant::now();
    let fly = || {
        let (mut rows, mut vision) = (Vec::new(), Vec::new());
        let kind = match estimator {
            Some(k) => k,
            None => ofloop::estimator_of(sc).map_err(|e| CliError::refused(e.to_string()))?,
        };
        let mut layer =
            ofloop::InLoop::new(ofloop::build_estimator(sc, kind).map_err(CliError::refused)?);
        if mcap {
            layer = layer.keeping_frames();
        }
        let (summary, mut est) = ofloop::fly_with(sc, layer, Some(&mut rows), Some(&mut vision))
            .map_err(CliError::refused)?;
        let provenance = ofloop::provenance(sc, est.estimator.as_ref());
        let frames = est.kept_frames.take().unwrap_or_default();
        let mcap = mcap
            .then(|| {
                ofcli::mcap_out::to_mcap(&ofcli::mcap_out::Flight {
                    rows: &rows,
                    vision: &vision,
                    frames: &frames,
                    camera: sc.camera,
                })
            })
            .transpose()
            .map_err(CliError::output)?;
        let run = run_folder::Flown {
            summary,
            rows,
            vision,
            provenance,
            mcap,
        };
        Ok((run, (est, t0.elapsed().as_secs_f64())))
    };
    let figure = |rows: &[_], (est, _): &(ofloop::InLoop, f64)| {
        Some(vision_figure(&sc.name, est.estimator.name(), rows))
    };
    let (s, (est, wall)) = run_folder::fly_into(out, fly, figure)?;
    run_folder::print_summary(&s)?;
    eprintln!(
        "ofvision: {} frames, {} failed, {:.2} ms per estimate, {:.2} ms a frame rendered; {:.1} s of flight in {wall:.2} s ({} real time); wrote {}",
        est.frames,
        est.failures,
        est.ms_per_estimate(),
        est.ms_per_frame_fetched(),
        s.flight_time_s,
        ofcli::progress::real_time(s.flight_time_s, wall),
        out.display()
    );
    Ok(Outcome::from_ok(s.landed_safely()))
}

fn run_campaign(
    scenario: &Path,
    runs: u64,
    estimator: Option<EstimatorKind>,
    args: &CampaignArgs,
) -> Result<Outcome, CliError> {
    let sc = vision_scenario(scenario, &args.overrides)?;
    let profiles = profiles(&args.profiles);
    if let Some(i) = args.replay {
        let p = *profiles
            .first()
            .ok_or_else(|| CliError::refused("--replay needs one profile"))?;
        let run_sc = run_scenario(&sc, p, args.level.unwrap_or(p.default_level()), i)?;
        let dir = args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("runs/replay-{p}-{i}")));
        return fly(&run_sc, estimator, &dir, args.mcap);
    }
    if let Some(o) = &args.out {
        ofio::output::check_file_target(o)?;
    }
    // Runs in parallel, each estimator on one OpenCV thread.
    ofvision::set_opencv_threads(1).map_err(CliError::refused)?;
    let plan = Plan {
        shard: args.shard,
        base: &sc,
        replay_prefix: format!(
            "ofvision campaign {}{}{}",
            scenario.display(),
            estimator.map_or(String::new(), |e| format!(" --estimator {e}")),
            args.set_suffix()
        ),
        runs,
    };
    let fly_run = |run_sc: &Scenario| {
        ofloop::fly(run_sc, estimator, None, None)
            .map_or_else(|e| Summary::refused(run_sc, &e.to_string()), |(s, _)| s)
    };
    let result = ofcli::campaigns::campaigns(&plan, &profiles, args, "ofvision", &fly_run)?;
    let kind = match estimator {
        Some(k) => k,
        None => ofloop::estimator_of(&sc).map_err(|e| CliError::refused(e.to_string()))?,
    };
    let built = ofloop::build_estimator(&sc, kind).map_err(CliError::refused)?;
    let provenance = ofloop::provenance(&sc, built.as_ref());
    ofcli::campaigns::write(&result, args.out.as_deref(), &provenance)?;
    Ok(Outcome::Success)
}

/// Record into `out`, replaced whole (an old recording never survives beside a new one).
fn record_into(
    sc: &Scenario,
    rec: &Recording,
    out: &Path,
    mcap: bool,
) -> Result<Outcome, CliError> {
    let stage = StagedDir::create(out)?;
    record(sc, rec, stage.path()).map_err(|e| match e {
        ofloop::record::RecordError::Write(w) => CliError::output(w),
        other => CliError::refused(other),
    })?;
    if mcap {
        ofcli::mcap_out::write_recording_mcap(stage.path())?;
    }
    stage.commit()?;
    eprintln!("ofvision: wrote {} frames to {}", rec.frames, out.display());
    Ok(Outcome::Success)
}
