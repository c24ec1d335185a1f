//! `ofsitl SCENARIO`: fly a scenario as the autopilot of a companion computer (module doc of
//! the `ofsitl` crate); prints the flight's summary (and writes it with `--out`).

use clap::Parser;
use ofsitl::{run, SitlOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    about = "The simulated RMAX as a MAVLink autopilot for a companion-computer runtime (ofrt)"
)]
struct Args {
    /// The scenario (its flow or target from the frames: they are rendered and streamed).
    scenario: PathBuf,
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
    /// Write the summary JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    let sc = match ofsim::scenario::Scenario::load(&a.scenario, &[]) {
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
    match run(&sc, &opts) {
        Ok((summary, report)) => {
            let json = serde_json::json!({ "summary": summary, "sitl": report.to_json() });
            let text = serde_json::to_string_pretty(&json).unwrap_or_default();
            println!("{text}");
            if let Some(out) = &a.out {
                if let Err(e) = ofio::output::write_atomic(out, text.as_bytes()) {
                    eprintln!("ofsitl: {e}");
                    return ExitCode::from(1);
                }
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("ofsitl: {e}");
            ExitCode::from(2)
        }
    }
}
