//! The C ABI end to end: the checked-in header is what cbindgen generates today; the no_std
//! static library builds with its own panic handler and pulls in neither std nor an allocator;
//! a C program linked against it flies the paper's point-mass landing and obstacle scenario.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn capi() -> PathBuf {
    root().join("crates/ofcore-capi")
}

#[test]
fn checked_in_header_is_current() {
    let config = cbindgen::Config::from_file(capi().join("cbindgen.toml")).unwrap();
    let bindings = cbindgen::Builder::new()
        .with_crate(capi())
        .with_config(config)
        .generate()
        .unwrap();
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let checked_in = std::fs::read(capi().join("include/ofcore.h")).unwrap();
    assert!(
        generated == checked_in,
        "crates/ofcore-capi/include/ofcore.h is stale: run `cargo xtask header` and commit it"
    );
}

/// Build the firmware static library in its own target directory (the outer cargo holds the
/// workspace's build lock) and return its path.
fn build_staticlib() -> PathBuf {
    let target_dir = root().join("target/capi-test");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root())
        .args([
            "build",
            "--quiet",
            "--profile",
            "firmware",
            "--manifest-path",
        ])
        .arg(capi().join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target_dir)
        .status()
        .unwrap();
    assert!(
        status.success(),
        "the no_std staticlib failed to build: std or unwinding leaked in?"
    );
    let lib = target_dir.join("firmware/libofcore.a");
    assert!(lib.exists());
    lib
}

fn symbols(lib: &Path) -> Vec<String> {
    let out = Command::new("nm")
        .arg(lib)
        .output()
        .expect("nm (binutils) is needed: cargo xtask setup");
    assert!(out.status.success());
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn staticlib_is_no_std_without_allocator_and_flies_the_c_landing() {
    let lib = build_staticlib();

    // No allocator, no std: no malloc/free family, no Rust allocator shims, no std symbols.
    let syms = symbols(&lib);
    let name = |l: &str| l.split_whitespace().last().unwrap_or("").to_owned();
    let forbidden = [
        "malloc",
        "free",
        "calloc",
        "realloc",
        "__rust_alloc",
        "__rust_dealloc",
        "__rg_alloc",
    ];
    for l in &syms {
        let n = name(l);
        assert!(
            !forbidden.contains(&n.as_str()),
            "allocator symbol in the staticlib: {l}"
        );
        assert!(!n.contains("3std"), "std symbol in the staticlib: {l}");
        // No panic machinery: core's panicking functions, the panic handler, unwinding.
        for panic in ["panic", "begin_unwind", "eh_personality", "unwind_resume"] {
            assert!(
                !n.to_lowercase().contains(panic),
                "panic machinery in the firmware library: {l}"
            );
        }
    }
    for api in [
        "of_controller_init",
        "of_controller_update",
        "of_params_paper",
        "of_flow_from_affine",
    ] {
        assert!(
            syms.iter().any(|l| l.ends_with(&format!(" T {api}"))),
            "{api} not exported"
        );
    }

    // The C program: compiled warning-free, linked against the library, run.
    let exe = root().join("target/capi-test/point_mass_landing");
    let status = Command::new("cc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-I",
        ])
        .arg(capi().join("include"))
        .arg(capi().join("c/point_mass_landing.c"))
        .arg(&lib)
        .args(["-lpthread", "-lm", "-o"])
        .arg(&exe)
        .status()
        .expect("a C compiler is needed: cargo xtask setup");
    assert!(status.success(), "the C program failed to compile or link");
    let out = Command::new(&exe).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    println!("{stdout}");
    assert!(out.status.success(), "C landing failed:\n{stdout}");

    let field = |line: &str, key: &str| -> f32 {
        line.split_whitespace()
            .find_map(|kv| kv.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("{key} missing in {line}"))
            .parse()
            .unwrap()
    };
    let tracking = stdout.lines().find(|l| l.starts_with("tracking")).unwrap();
    let avoidance = stdout.lines().find(|l| l.starts_with("avoidance")).unwrap();
    for line in [tracking, avoidance] {
        assert_eq!(field(line, "landed"), 1.0);
        assert!(field(line, "impact_m_s") < 0.5);
        assert!(field(line, "error_m") < 0.5);
    }
    assert_eq!(field(avoidance, "entries"), 1.0);
    assert_eq!(field(avoidance, "exits"), 1.0);
    let frame_imu = stdout.lines().find(|l| l.starts_with("frame_imu")).unwrap();
    assert_eq!(
        field(frame_imu, "ok"),
        1.0,
        "the frame IMU fields of OfMeasurements"
    );

    // The hostile-input program: every bad-input class through C.
    let hostile = root().join("target/capi-test/hostile_input");
    let status = Command::new("cc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-I",
        ])
        .arg(capi().join("include"))
        .arg(capi().join("c/hostile_input.c"))
        .arg(&lib)
        .args(["-lm", "-o"])
        .arg(&hostile)
        .status()
        .expect("a C compiler is needed: cargo xtask setup");
    assert!(
        status.success(),
        "the hostile-input program failed to compile or link"
    );
    let out = Command::new(&hostile).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    println!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        out.status.success() && text.starts_with("hostile ok"),
        "{text}"
    );
    assert!(field(&text, "cases") > 5000.0, "{text}");

    // The C ABI flies the same trajectory as the Rust API (same f32 code, same steps).
    let mut ctrl =
        ofcore::controller::Controller::<16>::new(ofcore::controller::ControllerParams::paper())
            .unwrap();
    let none = [None; 16];
    let flight =
        ofuav::point_mass::PointMassFlight::paper(&none, ofcore::controller::Mode::Tracking);
    let ofuav::point_mass::Outcome::Landed {
        impact_speed_m_s,
        t_s,
        ..
    } = ofuav::point_mass::fly(&mut ctrl, &flight, |_| {})
    else {
        panic!("Rust point mass did not land");
    };
    assert!((impact_speed_m_s - field(tracking, "impact_m_s")).abs() < 2e-3);
    assert!((t_s - field(tracking, "t_s")).abs() < 0.02);
}
