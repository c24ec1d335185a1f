//! What the SITL tests share: the repository's root, the landing's check, the autopilot's first
//! change to a mode, and the in-process flight their touchdowns are compared with.
#![allow(clippy::unwrap_used, dead_code)]

use ofsim::metrics::Summary;
use ofsitl::SitlReport;
use std::path::PathBuf;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Landed under 0.5 m/s within 0.5 m of the target.
pub fn assert_landed(s: &Summary) {
    assert!(s.landed_safely(), "{}", s.exit_reason);
    assert!(
        s.impact_speed_m_s.unwrap() < 0.5 && s.landing_error_m.unwrap() < 0.5,
        "{}",
        s.exit_reason
    );
}

/// When the autopilot first changed to `mode` (s), if it did.
pub fn first_mode_s(sitl: &SitlReport, mode: &str) -> Option<f64> {
    sitl.modes.iter().find(|(_, m)| m == mode).map(|(t, _)| *t)
}

/// `sitl_tracking` flown in process (the same estimator and controller, no runtime, no
/// MAVLink), and how far its touchdown is from `touchdown_ned_m` horizontally, m.
pub fn in_process_touchdown_apart_m(touchdown_ned_m: [f64; 3]) -> (Summary, f64) {
    let sc =
        ofsim::scenario::Scenario::load(&root().join("data/scenarios/sitl_tracking.toml"), &[])
            .unwrap();
    let mut log = Vec::new();
    let (inproc, _) = ofloop::in_loop::fly(&sc, None, Some(&mut log), None).unwrap();
    let p = log.last().unwrap().pos_ned_m;
    let q = touchdown_ned_m;
    (inproc, (p.x - q[0]).hypot(p.y - q[1]))
}
