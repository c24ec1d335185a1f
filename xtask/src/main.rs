//! `cargo xtask <task>`: ofuav's task runner.
//!
//! * `setup`  — install what a fresh Debian 12 machine lacks (as root with apt-get; otherwise
//!   print the exact command and stop).
//! * `test`   — setup, then every check CI runs: rustfmt, clippy `-D warnings`, the docs build
//!   with `-D warnings`, and the whole test suite (which compiles and runs the C ABI program).
//! * `demo [DIR]` — setup, then the main job: `ofsim report` flies the paper's scenarios and
//!   writes figures and a summary table into DIR (default `report/`).
//! * `header` — regenerate `crates/ofcore-capi/include/ofcore.h` with cbindgen.
//! * `fuzz [SECONDS]` — fuzz every target of `fuzz/` for SECONDS each (default 300); `test`
//!   replays the checked-in corpus and fuzzes 5 s each.
//! * `guard [--bless]` — fly what users see (report, campaign, vision flights, flow-bench) and
//!   compare its SHA-256 hashes with `xtask/guard.sha256` ([`guard`]).
//! * `python` — the checks against independent Python readers (`test` runs them too): a venv
//!   in `target/py` with pinned packages from PyPI, then `data/ulog`'s logs imported and
//!   compared with pyulog's, an all-vision landing's MCAP read by the mcap package, and
//!   pymavlink playing the autopilot of ofrt (its messages, rates and a mode change), and the
//!   Python package (`crates/py`) installed by pip and tested by pytest.

mod guard;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

/// Debian packages the workspace needs beyond the Rust toolchain, with a command that proves
/// each is there.
const SYSTEM_DEPS: &[(&str, &[&str])] = &[
    ("gcc", &["gcc", "--version"]),
    ("binutils", &["nm", "--version"]),
    ("libc6-dev", &["sh", "-c", "test -e /usr/include/stdio.h"]),
    (
        "fonts-dejavu-core",
        &[
            "sh",
            "-c",
            "test -e /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        ],
    ),
    // The `opencv` crate (crates/vision) binds Debian's OpenCV 4.6 through clang at build time.
    ("pkg-config", &["pkg-config", "--version"]),
    ("libopencv-dev", &["pkg-config", "--exists", "opencv4"]),
    ("clang", &["clang", "--version"]),
    // The checks against independent Python readers (pyulog), in a venv inside the clone.
    ("python3", &["python3", "--version"]),
    ("python3-venv", &["python3", "-c", "import ensurepip, venv"]),
    (
        "libclang-dev",
        &[
            "sh",
            "-c",
            "ls /usr/lib/llvm-*/lib/libclang.so 2>/dev/null | grep -q .",
        ],
    ),
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

fn run(what: &str, cmd: &mut Command) -> Result<(), String> {
    eprintln!("xtask: {what}");
    let status = cmd
        .status()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{what}: failed ({status})"))
    }
}

fn present(probe: &[&str]) -> bool {
    let Some((exe, args)) = probe.split_first() else {
        return false;
    };
    Command::new(exe)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

fn setup() -> Result<(), String> {
    let missing: Vec<&str> = SYSTEM_DEPS
        .iter()
        .filter(|(_, probe)| !present(probe))
        .map(|(pkg, _)| *pkg)
        .collect();
    if missing.is_empty() {
        eprintln!("xtask: system packages present");
    } else {
        let cmd = format!(
            "apt-get update && apt-get install -y --no-install-recommends {}",
            missing.join(" ")
        );
        if !is_root() {
            return Err(format!(
                "missing Debian packages: {}. Run as root:\n    sudo sh -c '{cmd}'",
                missing.join(", ")
            ));
        }
        run("apt-get update", Command::new("apt-get").arg("update"))?;
        run(
            &format!("apt-get install {}", missing.join(" ")),
            Command::new("apt-get")
                .args(["install", "-y", "--no-install-recommends"])
                .args(&missing)
                .env("DEBIAN_FRONTEND", "noninteractive"),
        )?;
    }
    for component in ["rustfmt", "clippy"] {
        let probe: &[&str] = if component == "rustfmt" {
            &["rustfmt", "--version"]
        } else {
            &["cargo", "clippy", "--version"]
        };
        if !present(probe) {
            run(
                &format!("rustup component add {component}"),
                Command::new("rustup").args(["component", "add", component]),
            )?;
        }
    }
    Ok(())
}

fn generate_header() -> Result<String, String> {
    let crate_dir = root().join("crates/ofcore-capi");
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml"))
        .map_err(|e| format!("cbindgen.toml: {e}"))?;
    let bindings = cbindgen::Builder::new()
        .with_crate(&crate_dir)
        .with_config(config)
        .generate()
        .map_err(|e| format!("cbindgen: {e}"))?;
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).map_err(|e| format!("cbindgen output: {e}"))
}

fn header() -> Result<(), String> {
    let path = root().join("crates/ofcore-capi/include/ofcore.h");
    std::fs::write(&path, generate_header()?).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("xtask: wrote {}", path.display());
    Ok(())
}

/// Workspaces kept apart from the main one (see the root Cargo.toml): the C ABI is linted and
/// documented too; the fuzz crate is only formatted here (it builds under `cargo fuzz`).
const SEPARATE_MANIFESTS: &[&str] = &["crates/ofcore-capi/Cargo.toml"];
/// The packages of the C ABI's workspace: the rlib with the code, the static library.
const CAPI_PACKAGES: &[&str] = &["ofcore-capi", "ofcore-staticlib"];
const FUZZ_MANIFEST: &str = "fuzz/Cargo.toml";

fn test() -> Result<(), String> {
    setup()?;
    let warnings_denied = ["--", "-D", "warnings"];
    run(
        "cargo fmt --check",
        cargo().args(["fmt", "--all", "--check"]),
    )?;
    run(
        "cargo fmt --check (fuzz)",
        cargo().args(["fmt", "--check", "--manifest-path", FUZZ_MANIFEST]),
    )?;
    run(
        "cargo clippy --all-targets -D warnings",
        cargo()
            .args(["clippy", "--workspace", "--all-targets"])
            .args(warnings_denied),
    )?;
    run(
        "cargo doc (warnings denied)",
        cargo()
            .args(["doc", "--workspace", "--no-deps"])
            .env("RUSTDOCFLAGS", "-D warnings"),
    )?;
    for manifest in SEPARATE_MANIFESTS {
        let sep = [
            "--manifest-path",
            manifest,
            "--target-dir",
            "target/separate",
        ];
        run(
            &format!("cargo fmt --check ({manifest})"),
            cargo().args(["fmt", "--all", "--check", "--manifest-path", manifest]),
        )?;
        // Package by package: the rlib's dev-dependencies (std) must not be unified into the
        // no_std static library.
        for package in CAPI_PACKAGES {
            run(
                &format!("cargo clippy -D warnings ({package})"),
                cargo()
                    .args(["clippy", "--all-targets", "-p", package])
                    .args(sep)
                    .args(warnings_denied),
            )?;
        }
        run(
            &format!("cargo doc ({manifest})"),
            cargo()
                .args(["doc", "--no-deps", "-p", "ofcore-capi"])
                .args(sep)
                .env("RUSTDOCFLAGS", "-D warnings"),
        )?;
        run(
            &format!("cargo test ({manifest}: the ABI round trip and bad inputs)"),
            cargo().args(["test", "-p", "ofcore-capi"]).args(sep),
        )?;
    }
    run(
        "cargo test --workspace",
        cargo().args(["test", "--workspace"]),
    )?;
    python_checks()?;
    fuzz_smoke(5)
}

/// The Python packages of the checks, pinned (PyPI).
const PYTHON_PACKAGES: &[&str] = &[
    "pyulog==1.3.0",
    "mcap==1.6.0",
    "numpy<3",
    "pymavlink==2.4.50",
    // The Python package's tests (crates/py): pytest, Gymnasium's checker, OpenCV's own
    // Python bindings to check the estimators against.
    "pytest==8.4.2",
    "gymnasium==1.2.2",
    "opencv-python-headless==4.10.0.84",
];

/// `python -m pip install`, quietly.
fn pip_install(python: &Path) -> Command {
    let mut c = Command::new(python);
    c.args([
        "-m",
        "pip",
        "install",
        "--quiet",
        "--disable-pip-version-check",
    ]);
    c
}

/// A venv in `target/py` with [`PYTHON_PACKAGES`] (made once; nothing outside the clone).
fn python_env() -> Result<PathBuf, String> {
    let venv = root().join("target/py");
    let python = venv.join("bin/python");
    if !python.exists() {
        run(
            "python3 -m venv target/py",
            Command::new("python3").args(["-m", "venv"]).arg(&venv),
        )?;
    }
    let stamp = venv.join("ofuav-packages");
    let want = PYTHON_PACKAGES.join("\n");
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(want.as_str()) {
        run(
            "pip install (target/py)",
            pip_install(&python).args(PYTHON_PACKAGES),
        )?;
        std::fs::write(&stamp, want).map_err(|e| format!("{}: {e}", stamp.display()))?;
    }
    Ok(python)
}

/// Checks against independent Python implementations: the ULog import against pyulog on both
/// of `data/ulog`'s real flight logs; an all-vision landing's MCAP read back by the mcap
/// package; pymavlink as the autopilot of ofrt.
fn python_checks() -> Result<(), String> {
    let python = python_env()?;
    run(
        "cargo build -p ofcli --bin ofvision",
        cargo().args(["build", "--quiet", "-p", "ofcli", "--bin", "ofvision"]),
    )?;
    let ofvision = root().join("target/debug/ofvision");
    let scratch = root().join("target/python-checks");
    for log in ["sample", "sample_log_small"] {
        let ulg = root().join(format!("data/ulog/{log}.ulg"));
        let frames = scratch.join(format!("{log}.csv"));
        let samples = scratch.join(format!("{log}-samples"));
        std::fs::create_dir_all(&scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
        run(
            &format!("ofvision import-ulog data/ulog/{log}.ulg"),
            Command::new(&ofvision)
                .arg("import-ulog")
                .arg(&ulg)
                .arg("--out")
                .arg(&frames)
                .arg("--samples")
                .arg(&samples),
        )?;
        run(
            &format!("the import of {log}.ulg against pyulog"),
            Command::new(&python)
                .arg(root().join("tests/python/ulog_vs_pyulog.py"))
                .args([&ulg, &frames, &samples]),
        )?;
    }
    // An all-vision landing, and an obstacle seen in the frames (its bearings on their own
    // channel).
    let checks = [
        ("vision_all_tracking", "mcap-flight", &[][..]),
        (
            "vision_avoidance_collision",
            "mcap-avoidance",
            &["200", "10"][..],
        ),
    ];
    for (scenario, folder, check_args) in checks {
        let flight = scratch.join(folder);
        let file = format!("data/scenarios/{scenario}.toml");
        run(
            &format!("ofvision fly {file} --mcap"),
            Command::new(&ofvision)
                .current_dir(root())
                .args(["fly", &file, "--mcap", "--out"])
                .arg(&flight),
        )?;
        run(
            &format!("{scenario}'s flight.mcap read back by the mcap package"),
            Command::new(&python)
                .arg(root().join("tests/python/mcap_check.py"))
                .arg(&flight)
                .args(check_args),
        )?;
    }
    run(
        "cargo build -p ofrt --bin ofrt",
        cargo().args(["build", "--quiet", "-p", "ofrt", "--bin", "ofrt"]),
    )?;
    run(
        "pymavlink as the autopilot: ofrt's messages, rates and a mode change",
        Command::new(&python)
            .arg(root().join("tests/python/pymavlink_peer.py"))
            .arg(root().join("target/debug/ofrt"))
            .arg(scratch.join("pymavlink")),
    )?;
    python_package(&python)
}

/// The Python package (`crates/py`): `pip install` from the checkout as a user does (maturin
/// from PyPI builds it), in the test profile so that it reuses the tests' build, then its
/// pytest suite against the command lines' outputs.
fn python_package(python: &Path) -> Result<(), String> {
    run(
        "cargo build -p ofcli (the CLIs the bindings are checked against)",
        cargo().args(["build", "--quiet", "-p", "ofcli", "--bins"]),
    )?;
    run(
        "pip install ./crates/py (maturin, profile dev)",
        pip_install(python)
            .args(["--force-reinstall", "--no-deps"])
            .arg(root().join("crates/py"))
            .env("MATURIN_PEP517_ARGS", "--profile dev"),
    )?;
    run(
        "pytest crates/py/tests",
        Command::new(python)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(root().join("crates/py/tests"))
            .env("OFUAV_BIN_DIR", root().join("target/debug")),
    )
}

/// The fuzz targets of `fuzz/`, with the longest input each is given (the C ABI's raw structs
/// need more bytes than the decoded inputs of the others).
const FUZZ_TARGETS: &[(&str, usize)] = &[
    ("controller_update", 512),
    ("spherical_flow", 512),
    ("affine_to_flow", 512),
    ("command_mapping", 512),
    ("c_abi", 4096),
];

/// Replay the checked-in corpus of every fuzz target, then fuzz each for `seconds` (new inputs
/// go to `fuzz/target/smoke-corpus/`, not into the checked-in corpus).
fn fuzz_smoke(seconds: u32) -> Result<(), String> {
    let has_nightly = Command::new("rustup")
        .args(["toolchain", "list"])
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("nightly"));
    if !has_nightly {
        return Err("fuzzing needs the nightly toolchain: rustup toolchain install nightly".into());
    }
    if !present(&["cargo", "fuzz", "--version"]) {
        run(
            "cargo install cargo-fuzz",
            cargo().args(["install", "cargo-fuzz", "--locked"]),
        )?;
    }
    let fuzz_dir = root().join("fuzz");
    for (t, max_len) in FUZZ_TARGETS {
        let scratch = fuzz_dir.join("target/smoke-corpus").join(t);
        std::fs::create_dir_all(&scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
        run(
            &format!("fuzz {t}: replay the corpus, then {seconds} s"),
            Command::new("cargo")
                .current_dir(&fuzz_dir)
                .args(["+nightly", "fuzz", "run", "-O", t])
                .arg(&scratch)
                .arg(fuzz_dir.join("corpus").join(t))
                .args([
                    "--",
                    &format!("-max_total_time={seconds}"),
                    &format!("-max_len={max_len}"),
                ]),
        )?;
    }
    Ok(())
}

fn demo() -> Result<(), String> {
    setup()?;
    let out = std::env::args().nth(2).unwrap_or_else(|| "report".into());
    run(
        &format!("the paper's scenarios, and five flown with vision in the loop -> {out}/"),
        cargo().args([
            "run",
            "--release",
            "-p",
            "ofcli",
            "--bin",
            "ofsim",
            "--",
            "report",
            "--out",
            &out,
        ]),
    )?;
    let json = format!("{out}/flow_bench.json");
    run(
        &format!("Table I on data/sequences -> {json}"),
        cargo()
            .args([
                "run",
                "--release",
                "-p",
                "ofbench",
                "--bin",
                "flow-bench",
                "--",
            ])
            .args([
                "data/sequences/descent",
                "data/sequences/translation",
                "data/sequences/rotation",
            ])
            .args(["--json", &json]),
    )
}

fn main() -> ExitCode {
    let task = std::env::args().nth(1).unwrap_or_default();
    let result = match task.as_str() {
        "setup" => setup(),
        "fuzz" => setup().and_then(|()| {
            fuzz_smoke(
                std::env::args()
                    .nth(2)
                    .and_then(|s| s.parse().ok())
                    .unwrap_or(300),
            )
        }),
        "test" => test(),
        "demo" => demo(),
        "header" => header(),
        "python" => setup().and_then(|()| python_checks()),
        "guard" => guard::guard(std::env::args().nth(2).as_deref() == Some("--bless")),
        _ => Err(
            "usage: cargo xtask <setup | test | demo [DIR] | header | fuzz [SECONDS] | guard [--bless] | python>"
                .into(),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}
