//! `ofsitl SCENARIO`: fly a scenario as the autopilot of a companion computer (module doc of
//! the `ofsitl` crate); prints the flight's summary (and writes it with `--out`). With
//! `--runtime CONFIG`, ofrt itself is the companion, in lockstep: no network, as fast as the
//! machine goes, the same flight every time.

use clap::Parser;
use ofsitl::{run, run_lockstep, SitlOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    about = "The simulated RMAX as a MAVLink autopilot for a companion-computer runtime (ofrt)"
)]
struct Args {
    /// The scenario (its flow or target from the frames: they are rendered and streamed).
    scenario: PathBuf,
    /// Override a scenario key, `KEY=VALUE` (as `ofsim fly --set`; repeatable), e.g.
    /// `--set seed=7`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The companion computer's MAVLink endpoint.
    #[arg(long, default_value = "udpin:127.0.0.1:14540")]
    companion: String,
    /// The ground station's MAVLink endpoint.
    #[arg(long, default_value = "udpin:127.0.0.1:14550")]
    gcs: String,
    /// The frame stream's TCP address.
    #[arg(long, default_value = "127.0.0.1:5600")]
    frames: String,
    /// Simulated seconds per wall second, 0.01 to 100.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Start in Offboard (no ground station needed).
    #[arg(long)]
    start_offboard: bool,
    /// Refuse the switch to Offboard unless setpoints are arriving, as PX4 does (ofrt's
    /// `safety.prime_offboard` streams them).
    #[arg(long)]
    px4_offboard_check: bool,
    /// Fault: the frames stop at this simulation time, s.
    #[arg(long)]
    frames_stop_at: Option<f64>,
    /// Fault: the IMU messages stop at this time, s.
    #[arg(long)]
    imu_stop_at: Option<f64>,
    /// Fault: everything the autopilot sends stops at this time, s.
    #[arg(long)]
    link_drop_at: Option<f64>,
    /// The mode switches to Hold at this time, s.
    #[arg(long)]
    hold_at: Option<f64>,
    /// Fly ofrt configured by this file as the companion, in lockstep (no network, no wall
    /// clock; `--companion`, `--gcs`, `--frames` and `--speed` unused, `--start-offboard`
    /// implied): the summary gains the runtime's report, and the exit is 1 unless it lands.
    #[arg(long)]
    runtime: Option<PathBuf>,
    /// With `--runtime`: the runtime's log folder (steps.csv, frames.csv, run.mcap), written
    /// whole when the flight ends.
    #[arg(long, requires = "runtime")]
    runtime_out: Option<PathBuf>,
    /// Write the summary JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let loaded = ofsim::scenario::parse_set_args(&a.set)
        .and_then(|set| ofsim::scenario::Scenario::load(&a.scenario, &set));
    let sc = match loaded {
        Ok(sc) => sc,
        Err(e) => {
            eprintln!("ofsitl: {e}");
            return ExitCode::from(2);
        }
    };
    if !(0.01..=100.0).contains(&a.speed) {
        eprintln!("ofsitl: --speed must be 0.01 to 100");
        return ExitCode::from(2);
    }
    let faults = [
        ("--frames-stop-at", a.frames_stop_at),
        ("--imu-stop-at", a.imu_stop_at),
        ("--link-drop-at", a.link_drop_at),
        ("--hold-at", a.hold_at),
    ];
    if let Some((flag, _)) = faults
        .iter()
        .find(|(_, t)| t.is_some_and(|t| !(t >= 0.0 && t.is_finite())))
    {
        // A NaN time never came: the fault was silently not injected.
        eprintln!("ofsitl: {flag} must be a time of at least 0 s");
        return ExitCode::from(2);
    }
    let opts = SitlOptions {
        companion_url: a.companion,
        gcs_url: a.gcs,
        frames_addr: a.frames,
        speed: a.speed,
        start_offboard: a.start_offboard,
        px4_offboard_check: a.px4_offboard_check,
        frames_stop_at_s: a.frames_stop_at,
        imu_stop_at_s: a.imu_stop_at,
        link_drop_at_s: a.link_drop_at,
        hold_at_s: a.hold_at,
        ..SitlOptions::default()
    };
    let flown = match &a.runtime {
        Some(cfg) => lockstep(&sc, opts, cfg, a.runtime_out.as_deref()),
        None => run(&sc, &opts)
            .map(|(summary, report)| {
                let json = serde_json::json!({ "summary": summary, "sitl": report.to_json() });
                (json, true)
            })
            .map_err(|e| e.to_string()),
    };
    match flown {
        Ok((json, ok)) => {
            let text = serde_json::to_string_pretty(&json).unwrap_or_default();
            println!("{text}");
            if let Some(out) = &a.out {
                if let Err(e) = ofio::output::write_atomic(out, text.as_bytes()) {
                    eprintln!("ofsitl: {e}");
                    return ExitCode::from(3);
                }
            }
            if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("ofsitl: {e}");
            ExitCode::from(2)
        }
    }
}

/// The flight with ofrt of `config` in lockstep, its log into `log_dir`: the summary JSON (with
/// the runtime's report) and whether it landed safely.
fn lockstep(
    sc: &ofsim::scenario::Scenario,
    opts: SitlOptions,
    config: &std::path::Path,
    log_dir: Option<&std::path::Path>,
) -> Result<(serde_json::Value, bool), String> {
    let cfg = ofrt::RuntimeConfig::load(config).map_err(|e| e.to_string())?;
    let log = match log_dir {
        Some(dir) => ofrt::log::Log::create(dir).map_err(|e| format!("{}: {e}", dir.display()))?,
        None => ofrt::log::Log::none(),
    };
    let mut companion = ofsitl::companion::Ofrt::new(cfg, log).map_err(|e| e.to_string())?;
    let opts = SitlOptions {
        start_offboard: true,
        ..opts
    };
    // A refused flight leaves no log folder (the staging one is dropped).
    let (summary, sitl) = run_lockstep(sc, &opts, &mut companion).map_err(|e| e.to_string())?;
    let report = companion.finish();
    eprintln!("{}", report.summary());
    let ok = summary.landed_safely();
    let json = serde_json::json!({
        "summary": summary,
        "sitl": sitl.to_json(),
        "runtime": {
            "steps": report.steps,
            "setpoints": report.setpoints,
            "frames": report.frames,
            "frames_without_imu": report.frames_without_imu,
            "non_finite": report.non_finite,
            "land_requests": report.land_requests,
            "transitions": report.transitions,
        },
    });
    Ok((json, ok))
}
