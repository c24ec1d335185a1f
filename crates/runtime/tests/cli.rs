//! Values that cannot be meant are refused before anything starts: the `ofrt` binary's flags
//! (exit 2, naming the flag) and a configuration built in code.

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

#[test]
fn a_configuration_changed_in_code_is_checked_when_started() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/runtime/sitl.toml"
    ))
    .unwrap();
    let mut cfg = ofrt::RuntimeConfig::from_toml(&text, "sitl.toml").unwrap();
    // Its period overflowed the loop's Duration: a panic in `run`.
    cfg.rate_hz = 1e-300;
    let err = ofrt::Runtime::start(cfg, ofrt::log::Log::none())
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("rate_hz"), "{err}");
}
