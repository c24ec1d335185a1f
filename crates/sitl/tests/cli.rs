//! The `ofsitl` binary's flags: a value that cannot be meant is refused with exit 2, naming the
//! flag, before the simulation starts.

#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn a_speed_or_a_fault_time_that_cannot_be_meant_is_refused() {
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/scenarios/sitl_tracking.toml"
    );
    // A speed of 1e-300 overflowed the pacing's Duration (a panic); a NaN fault time never
    // came, so the fault was silently not injected.
    for (flag, bad) in [
        ("--speed", "1e-300"),
        ("--speed", "nan"),
        ("--frames-stop-at", "nan"),
        ("--imu-stop-at", "inf"),
        ("--link-drop-at", "-1"),
        ("--hold-at", "nan"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_ofsitl"))
            .args([scenario, &format!("{flag}={bad}")])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {bad}: {stderr}");
        assert!(stderr.contains(flag), "{flag} {bad}: {stderr}");
    }
}
