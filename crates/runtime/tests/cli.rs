//! The `ofrt` binary's flags: a value that cannot be meant is refused with exit 2, naming the
//! flag, before anything starts.

#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn a_duration_that_is_not_a_positive_time_is_refused() {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/runtime/sitl.toml");
    // NaN, 0 and negative durations ran until killed; 1e300 panicked.
    for bad in ["nan", "0", "-1", "inf", "1e300", "ten"] {
        let out = Command::new(env!("CARGO_BIN_EXE_ofrt"))
            .args([config, "--duration", bad])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--duration {bad}: {stderr}");
        assert!(stderr.contains("--duration"), "--duration {bad}: {stderr}");
    }
}
