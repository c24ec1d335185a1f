//! The hostile-input suite: the command lines fed what a hostile but realistic user would, one
//! case per class (scenario files, `--set` and flags, recorded folders, outputs to read-only,
//! full and non-regular places, a kill during a write, two writers). Each case asserts the
//! clear error (its exit code and what it names) and that nothing is lost or mixed. The cases
//! run as a table; the test prints how many were tried and passed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scenario(name: &str) -> String {
    repo()
        .join(format!("data/scenarios/{name}.toml"))
        .display()
        .to_string()
}

fn bin(name: &str) -> Command {
    Command::new(match name {
        "ofsim" => env!("CARGO_BIN_EXE_ofsim"),
        _ => env!("CARGO_BIN_EXE_ofvision"),
    })
}

fn run(name: &str, args: &[&str]) -> Output {
    bin(name).args(args).output().unwrap()
}

/// The exit code and stderr of `tool args`, checked against `code` and every fragment.
fn expect(tool: &str, args: &[&str], code: i32, fragments: &[&str]) -> Result<Output, String> {
    let o = run(tool, args);
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.code() != Some(code) {
        return Err(format!(
            "exit {:?}, expected {code}: {tool} {args:?}\n{err}",
            o.status.code()
        ));
    }
    if let Some(f) = fragments.iter().find(|f| !err.contains(**f)) {
        return Err(format!("stderr lacks `{f}`: {tool} {args:?}\n{err}"));
    }
    Ok(o)
}

/// A scenario file in `dir` from `text`.
fn write_scenario(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

const MIN: &str = "name = \"h\"\n[initial]\nposition_ned_m = [4.0, 4.0, -20.0]\n";

fn mkfifo(p: &Path) {
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// Every entry of `dir`, recursively, as relative paths (to find temporary files left behind).
fn entries(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            out.push(p.strip_prefix(dir).unwrap().display().to_string());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out.sort();
    out
}

type Case = (&'static str, Box<dyn Fn(&Path) -> Result<(), String>>);

/// Scenario files and `--set`: every number checked, errors name the file or the flag, the
/// key and the line; nothing hangs, nothing reads without bound.
fn scenario_cases() -> Vec<Case> {
    let set_case = |name: &'static str, set: &'static str, key: &'static str| -> Case {
        (
            name,
            Box::new(move |d: &Path| {
                let out = d.join("o").display().to_string();
                let sc = scenario("tracking");
                let flag = format!("--set `{set}`");
                expect(
                    "ofsim",
                    &["fly", &sc, "--out", &out, "--set", set],
                    2,
                    &[&flag, key],
                )
                .map(|_| ())
            }),
        )
    };
    vec![
        (
            "a type error names the file, the line and the key",
            Box::new(|d: &Path| {
                let p = write_scenario(
                    d,
                    "t.toml",
                    &format!("{MIN}[controller]\nk_p_m_s = \"2.5\"\n"),
                );
                expect(
                    "ofsim",
                    &["fly", &p],
                    2,
                    &["t.toml:5", "controller.k_p_m_s"],
                )
                .map(|_| ())
            }),
        ),
        (
            "an unknown key is named with its line",
            Box::new(|d: &Path| {
                let p = write_scenario(d, "u.toml", &format!("{MIN}[wind]\nspeed = 3\n"));
                expect(
                    "ofsim",
                    &["fly", &p],
                    2,
                    &["u.toml:5", "wind.speed", "unknown key"],
                )
                .map(|_| ())
            }),
        ),
        set_case(
            "a bad --set value is blamed on the flag",
            "controller.k_p_m_s=-1",
            "controller.k_p_m_s",
        ),
        set_case(
            "a tiny time step is refused (no hang)",
            "sim.dt_s=1e-300",
            "sim.dt_s",
        ),
        set_case(
            "a thrust lag RK4 cannot integrate is refused (it diverged at once)",
            "vehicle.thrust_time_constant_s=1e-300",
            "vehicle.thrust_time_constant_s",
        ),
        set_case(
            "a torque lag under half a step is refused, named as the torque's",
            "vehicle.torque_time_constant_s=0.0003",
            "vehicle.torque_time_constant_s",
        ),
        set_case(
            "a negative torque lag is named as the torque's",
            "vehicle.torque_time_constant_s=-1",
            "vehicle.torque_time_constant_s",
        ),
        set_case(
            "a drag RK4 cannot integrate is refused",
            "vehicle.drag_n_per_m2_s2=1e300",
            "vehicle.drag_n_per_m2_s2",
        ),
        set_case(
            "a start at 1e300 m/s is refused",
            "initial.velocity_ned_m_s=[1e300, 0, 0]",
            "initial.velocity_ned_m_s",
        ),
        set_case(
            "a tiny camera rate is refused",
            "camera.rate_hz=1e-300",
            "camera.rate_hz",
        ),
        set_case(
            "a NaN wind is refused",
            "wind.steady_ned_m_s=[nan, 0, 0]",
            "wind.steady_ned_m_s",
        ),
        set_case(
            "wind without drag is refused",
            "wind.steady_ned_m_s=[3.0, 0, 0]",
            "vehicle.drag_n_per_m2_s2",
        ),
        set_case(
            "gusts without a correlation time",
            "wind.gust_sigma_m_s=1.0",
            "wind.gust_time_constant_s",
        ),
        set_case(
            "NaN obstacle noise",
            "detection.obstacle_flow_noise_1_s=nan",
            "detection.obstacle_flow_noise_1_s",
        ),
        set_case(
            "negative obstacle noise",
            "detection.obstacle_bearing_noise_rad=-1",
            "detection.obstacle_bearing_noise_rad",
        ),
        set_case("a day of latency", "latency.flow_s=86400", "latency.flow_s"),
        set_case(
            "a 4e9 px camera",
            "camera.width_px=4000000000",
            "camera.width_px",
        ),
        set_case("an infinite focal length", "camera.f_px=inf", "camera.f_px"),
        set_case(
            "a start 1e9 m away",
            "initial.position_ned_m=[1e9, 0, -20]",
            "initial.position_ned_m",
        ),
        set_case(
            "the vehicle's mass in [controller]",
            "controller.mass_kg=10",
            "vehicle.mass_kg",
        ),
        set_case(
            "an attitude clip of -1",
            "controller.attitude_response.max_angle_error_rad=-1",
            "max_angle_error_rad",
        ),
        set_case(
            "a mass that overflows f32",
            "vehicle.mass_kg=3e38",
            "vehicle",
        ),
        set_case("an override into a value", "seed.x=1", "seed.x"),
        (
            "NaN sweep bounds are refused",
            Box::new(|d: &Path| {
                let out = d.join("s.csv").display().to_string();
                let sc = scenario("fov_domain");
                expect(
                    "ofsim",
                    &["sweep", &sc, "--out", &out, "--set", "sweep.x_m.min=nan"],
                    2,
                    &["sweep"],
                )
                .map(|_| ())
            }),
        ),
        (
            "2^32 x 2^32 starts are refused, not wrapped to none",
            Box::new(|d: &Path| {
                let out = d.join("s.csv").display().to_string();
                let sc = scenario("fov_domain");
                let (x, y) = ("sweep.x_m.count=4294967296", "sweep.y_m.count=4294967296");
                expect(
                    "ofsim",
                    &["sweep", &sc, "--out", &out, "--set", x, "--set", y],
                    2,
                    &["at most"],
                )
                .map(|_| ())
            }),
        ),
        (
            "a FIFO as the scenario is refused at once",
            Box::new(|d: &Path| {
                let fifo = d.join("fifo.toml");
                mkfifo(&fifo);
                let t0 = Instant::now();
                expect(
                    "ofsim",
                    &["fly", fifo.to_str().unwrap()],
                    2,
                    &["not a regular file"],
                )?;
                (t0.elapsed() < Duration::from_secs(5))
                    .then_some(())
                    .ok_or_else(|| "waited on the FIFO".into())
            }),
        ),
        (
            "/dev/zero as the scenario is refused",
            Box::new(|_: &Path| {
                expect("ofsim", &["fly", "/dev/zero"], 2, &["not a regular file"]).map(|_| ())
            }),
        ),
        (
            "two million obstacles are refused by size before parsing",
            Box::new(|d: &Path| {
                let mut text = MIN.to_owned();
                for _ in 0..60_000 {
                    text.push_str("[[obstacles]]\nposition_ned_m = [50.0, 50.0, -5.0]\n");
                }
                let p = write_scenario(d, "big.toml", &text);
                expect("ofsim", &["fly", &p], 2, &["limit"]).map(|_| ())
            }),
        ),
        (
            "an estimator parameter out of its range is named with its range before a frame",
            Box::new(|d: &Path| {
                let out = d.join("o").display().to_string();
                let sc = scenario("vision_tracking");
                expect(
                    "ofvision",
                    &[
                        "fly",
                        &sc,
                        "--out",
                        &out,
                        "--set",
                        "flow.estimator_params.min_distance_px=inf",
                    ],
                    2,
                    &[
                        "flow.estimator_params.min_distance_px",
                        "must be 0 to 1024 px",
                    ],
                )?;
                if d.join("o").exists() {
                    return Err("an output was written".into());
                }
                Ok(())
            }),
        ),
        (
            "seventeen obstacles are refused: ofcore's capacity",
            Box::new(|d: &Path| {
                let mut text = MIN.to_owned();
                for k in 0..17 {
                    text.push_str(&format!(
                        "[[obstacles]]\nposition_ned_m = [{}.0, 50.0, -5.0]\n",
                        3 * k
                    ));
                }
                let p = write_scenario(d, "o.toml", &text);
                expect("ofsim", &["fly", &p], 2, &["obstacles", "at most 16"]).map(|_| ())
            }),
        ),
    ]
}

/// Command-line flags: counts and levels checked before anything is allocated or flown.
fn flag_cases() -> Vec<Case> {
    let case =
        |name: &'static str, tool: &'static str, args: Vec<String>, frag: &'static str| -> Case {
            (
                name,
                Box::new(move |_: &Path| {
                    let a: Vec<&str> = args.iter().map(String::as_str).collect();
                    expect(tool, &a, 2, &[frag]).map(|_| ())
                }),
            )
        };
    let noisy = scenario("noisy_tracking");
    let camp = |extra: &[&str]| {
        let mut v = vec!["campaign".to_owned(), noisy.clone(), "--quiet".to_owned()];
        v.extend(extra.iter().map(|s| (*s).to_owned()));
        v
    };
    let att = |extra: &[&str]| {
        let mut v = vec!["attitude-sweep".to_owned(), noisy.clone()];
        v.extend(extra.iter().map(|s| (*s).to_owned()));
        v
    };
    let rec = |extra: &[&str]| {
        let mut v = vec![
            "record".to_owned(),
            scenario("seq_descent"),
            "--out".into(),
            "/tmp/ofuav-never".into(),
        ];
        v.extend(extra.iter().map(|s| (*s).to_owned()));
        v
    };
    vec![
        case(
            "a billion runs",
            "ofsim",
            camp(&["--runs", "1000000000"]),
            "runs must be",
        ),
        case(
            "2^64 - 1 runs",
            "ofsim",
            camp(&["--runs", "18446744073709551615"]),
            "runs must be",
        ),
        case("zero runs", "ofsim", camp(&["--runs", "0"]), "runs must be"),
        case(
            "a NaN level",
            "ofsim",
            camp(&["--level", "nan", "--runs", "2"]),
            "finite",
        ),
        case(
            "a frame drop rate of 1",
            "ofsim",
            camp(&["--profiles", "frame_drop", "--level", "1.0", "--runs", "2"]),
            "faults",
        ),
        case(
            "a misspelt profile",
            "ofsim",
            camp(&["--profiles", "frame_dorp"]),
            "frame_dorp",
        ),
        case("zero seeds", "ofsim", att(&["--seeds", "0"]), "--seeds"),
        case(
            "2^64 - 1 seeds",
            "ofsim",
            att(&["--seeds", "18446744073709551615"]),
            "--seeds",
        ),
        case(
            "impossible natural frequencies",
            "ofsim",
            att(&["--omegas", "nan,-5,0,inf"]),
            "--omegas",
        ),
        case(
            "a shard beyond its count",
            "ofsim",
            vec![
                "sweep".into(),
                scenario("fov_domain"),
                "--out".into(),
                "/tmp/ofuav-never.csv".into(),
                "--shard".into(),
                "5/2".into(),
            ],
            "0 <= K < N",
        ),
        case(
            "a NaN pixel noise",
            "ofvision",
            rec(&["--pixel-noise", "nan"]),
            "pixel noise",
        ),
        case(
            "a pixel noise beyond the gray range, recorded",
            "ofvision",
            rec(&["--pixel-noise", "1e6"]),
            "pixel noise",
        ),
        // Flown, its frames were saturated noise, and the pad's search over them took minutes.
        case(
            "a pixel noise beyond the gray range, flown",
            "ofvision",
            vec![
                "fly".into(),
                scenario("vision_all_tracking"),
                "--out".into(),
                "/tmp/ofuav-never".into(),
                "--set".into(),
                "flow.pixel_noise=1e6".into(),
            ],
            "flow.pixel_noise",
        ),
        case("zero frames", "ofvision", rec(&["--frames", "0"]), "frames"),
        case(
            "a misspelt estimator",
            "ofvision",
            vec![
                "fly".into(),
                scenario("vision_tracking"),
                "--out".into(),
                "/tmp/ofuav-never".into(),
                "--estimator".into(),
                "sift".into(),
            ],
            "sift",
        ),
        case(
            "a vision scenario for ofsim alone",
            "ofsim",
            vec!["fly".into(), scenario("vision_tracking")],
            "ofvision",
        ),
    ]
}

/// Sweep parts and recorded folders: malformed input is an error that names it.
fn input_file_cases() -> Vec<Case> {
    vec![
        (
            "merging garbage",
            Box::new(|d: &Path| {
                let g = d.join("g.csv");
                std::fs::write(&g, "not,a\nsweep,part\n").unwrap();
                let out = d.join("m.csv").display().to_string();
                expect(
                    "ofsim",
                    &["merge", g.to_str().unwrap(), "--out", &out],
                    2,
                    &["g.csv"],
                )?;
                (!d.join("m.csv").exists())
                    .then_some(())
                    .ok_or_else(|| "wrote a merge".into())
            }),
        ),
        (
            "merging nothing",
            Box::new(|d: &Path| {
                let e = d.join("empty.csv");
                std::fs::write(&e, "index,x0_ned_m,y0_ned_m,z0_ned_m,exit,impact_speed_m_s,landing_error_m,flight_time_s\n").unwrap();
                let out = d.join("m.csv").display().to_string();
                expect(
                    "ofsim",
                    &["merge", e.to_str().unwrap(), "--out", &out],
                    2,
                    &["no start"],
                )
                .map(|_| ())
            }),
        ),
        (
            "a start beyond the sweep",
            Box::new(|d: &Path| {
                let e = d.join("far.csv");
                std::fs::write(&e, "index,x0_ned_m,y0_ned_m,z0_ned_m,exit,impact_speed_m_s,landing_error_m,flight_time_s\n18446744073709551615,0,0,-20,landed,0.1,0.1,10\n").unwrap();
                let out = d.join("m.csv").display().to_string();
                let sc = scenario("fov_domain");
                expect(
                    "ofsim",
                    &[
                        "merge",
                        e.to_str().unwrap(),
                        "--out",
                        &out,
                        "--scenario",
                        &sc,
                    ],
                    2,
                    &["beyond"],
                )
                .map(|_| ())
            }),
        ),
        (
            "a camera.toml with an infinite principal point",
            Box::new(|d: &Path| {
                let seq = d.join("seq");
                copy_dir(&repo().join("data/sequences/rotation"), &seq);
                let cam = std::fs::read_to_string(seq.join("camera.toml")).unwrap();
                std::fs::write(seq.join("camera.toml"), format!("{cam}cx_px = inf\n")).unwrap();
                let out = ofvision::recorded::Sequence::open(&seq);
                match out {
                    Err(e) if e.to_string().contains("cx_px") => Ok(()),
                    Err(e) => Err(format!("unclear: {e}")),
                    Ok(_) => Err("accepted cx_px = inf".into()),
                }
            }),
        ),
        (
            "/dev/zero as frames.csv",
            Box::new(|d: &Path| {
                let seq = d.join("seq0");
                copy_dir(&repo().join("data/sequences/rotation"), &seq);
                std::fs::remove_file(seq.join("frames.csv")).unwrap();
                std::os::unix::fs::symlink("/dev/zero", seq.join("frames.csv")).unwrap();
                match ofvision::recorded::Sequence::open(&seq) {
                    Err(e) if e.to_string().contains("not a regular file") => Ok(()),
                    Err(e) => Err(format!("unclear: {e}")),
                    Ok(_) => Err("read /dev/zero".into()),
                }
            }),
        ),
    ]
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.join("frames")).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
    for e in std::fs::read_dir(from.join("frames")).unwrap().flatten() {
        std::fs::copy(e.path(), to.join("frames").join(e.file_name())).unwrap();
    }
}

/// Honest outcomes: a hard touchdown is a crash with a non-zero exit.
fn outcome_cases() -> Vec<Case> {
    vec![(
        "a 12 m/s touchdown is a crash, exit 1",
        Box::new(|d: &Path| {
            let out = d.join("crash").display().to_string();
            let sc = scenario("tracking");
            let o = expect(
                "ofsim",
                &[
                    "fly",
                    &sc,
                    "--out",
                    &out,
                    "--no-plots",
                    "--set",
                    "initial.position_ned_m=[0, 0, -2]",
                    "--set",
                    "initial.velocity_ned_m_s=[0, 0, 12]",
                ],
                1,
                &[],
            )?;
            let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            (s["exit"] == "crashed")
                .then_some(())
                .ok_or_else(|| format!("exit {}", s["exit"]))
        }),
    )]
}

/// Outputs: never replaced when not a regular file (or folder), never partial.
fn output_cases() -> Vec<Case> {
    let noisy = scenario("noisy_tracking");
    let n2 = noisy.clone();
    let n3 = noisy.clone();
    let n4 = noisy.clone();
    vec![
        (
            "a level out of its profile's range is blamed on the flags, not on --set",
            Box::new(move |d: &Path| {
                let out = d.join("c.json").display().to_string();
                let o = expect(
                    "ofsim",
                    &[
                        "campaign",
                        &n4,
                        "--profiles",
                        "frame_drop",
                        "--levels",
                        "1e300",
                        "--out",
                        &out,
                    ],
                    2,
                    &[
                        "`--profiles frame_drop --level 1e300`",
                        "rates must be in [0, 1)",
                    ],
                )?;
                let err = String::from_utf8_lossy(&o.stderr);
                (!err.contains("--set"))
                    .then_some(())
                    .ok_or_else(|| err.into_owned())
            }),
        ),
        (
            "a campaign to /dev/null leaves the device",
            Box::new(move |_: &Path| {
                expect(
                    "ofsim",
                    &[
                        "campaign",
                        &noisy,
                        "--runs",
                        "2",
                        "--quiet",
                        "--out",
                        "/dev/null",
                    ],
                    3,
                    &["/dev/null", "a device"],
                )?;
                use std::os::unix::fs::FileTypeExt;
                let t = std::fs::metadata("/dev/null").unwrap().file_type();
                t.is_char_device()
                    .then_some(())
                    .ok_or_else(|| "/dev/null replaced".into())
            }),
        ),
        (
            "a sweep to a symbolic link leaves the link",
            Box::new(|d: &Path| {
                let target = d.join("real.csv");
                std::fs::write(&target, "keep").unwrap();
                let link = d.join("link.csv");
                std::os::unix::fs::symlink(&target, &link).unwrap();
                let sc = scenario("fov_domain");
                expect(
                    "ofsim",
                    &[
                        "sweep",
                        &sc,
                        "--out",
                        link.to_str().unwrap(),
                        "--quiet",
                        "--set",
                        "sweep.x_m.count=2",
                        "--set",
                        "sweep.y_m.count=2",
                    ],
                    3,
                    &["symbolic link"],
                )?;
                let kept = std::fs::read_to_string(&target).unwrap() == "keep"
                    && std::fs::symlink_metadata(&link)
                        .unwrap()
                        .file_type()
                        .is_symlink();
                kept.then_some(())
                    .ok_or_else(|| "the link or its file changed".into())
            }),
        ),
        (
            "a fly over a regular file is refused, the file kept",
            Box::new(|d: &Path| {
                let f = d.join("afile");
                std::fs::write(&f, "keep").unwrap();
                let sc = scenario("tracking");
                expect(
                    "ofsim",
                    &["fly", &sc, "--out", f.to_str().unwrap(), "--no-plots"],
                    3,
                    &["a regular file"],
                )?;
                (std::fs::read_to_string(&f).unwrap() == "keep")
                    .then_some(())
                    .ok_or_else(|| "replaced".into())
            }),
        ),
        (
            "a fly into a folder ofuav did not write is refused, the folder kept",
            Box::new(|d: &Path| {
                let home = d.join("home");
                std::fs::create_dir(&home).unwrap();
                std::fs::write(home.join("thesis.tex"), "keep").unwrap();
                let sc = scenario("tracking");
                expect(
                    "ofsim",
                    &["fly", &sc, "--out", home.to_str().unwrap(), "--no-plots"],
                    3,
                    &["did not write"],
                )?;
                let kept = std::fs::read_to_string(home.join("thesis.tex")).unwrap() == "keep";
                // Its own output, though, is replaced by the next run.
                let out = d.join("run");
                let fly = ["fly", &sc, "--out", out.to_str().unwrap(), "--no-plots"];
                expect("ofsim", &fly, 0, &[])?;
                expect("ofsim", &fly, 0, &[])?;
                kept.then_some(())
                    .ok_or_else(|| "the folder's file changed".into())
            }),
        ),
        (
            "a merge into a FIFO is refused without blocking",
            Box::new(|d: &Path| {
                let fifo = d.join("out.csv");
                mkfifo(&fifo);
                let part = d.join("p.csv");
                std::fs::write(&part, "index,x0_ned_m,y0_ned_m,z0_ned_m,exit,impact_speed_m_s,landing_error_m,flight_time_s\n0,0,0,-20,landed,0.1,0.1,10\n").unwrap();
                expect(
                    "ofsim",
                    &[
                        "merge",
                        part.to_str().unwrap(),
                        "--out",
                        fifo.to_str().unwrap(),
                    ],
                    3,
                    &["a FIFO"],
                )
                .map(|_| ())
            }),
        ),
        (
            "a read-only folder: a clear error, no temporary file",
            Box::new(move |d: &Path| {
                let ro = d.join("ro");
                std::fs::create_dir(&ro).unwrap();
                let out = ro.join("c.json");
                let mut perm = std::fs::metadata(&ro).unwrap().permissions();
                std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
                std::fs::set_permissions(&ro, perm).unwrap();
                // Root writes anywhere: then this case is about the temporary file only.
                let o = run(
                    "ofsim",
                    &[
                        "campaign",
                        &n2,
                        "--runs",
                        "2",
                        "--quiet",
                        "--out",
                        out.to_str().unwrap(),
                    ],
                );
                let left: Vec<String> =
                    entries(&ro).into_iter().filter(|e| e != "c.json").collect();
                let mut perm = std::fs::metadata(&ro).unwrap().permissions();
                std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
                std::fs::set_permissions(&ro, perm).unwrap();
                let code = o.status.code();
                if !left.is_empty() {
                    return Err(format!("left {left:?}"));
                }
                (code == Some(3) || (code == Some(0) && out.is_file()))
                    .then_some(())
                    .ok_or_else(|| format!("exit {code:?}"))
            }),
        ),
        (
            "a full disk keeps the old file whole and leaves no temporary file",
            Box::new(move |d: &Path| {
                let out = d.join("camp.json");
                std::fs::write(&out, "old").unwrap();
                // RLIMIT_FSIZE: writes past 64 bytes fail with EFBIG, as on a full disk.
                let o = unsafe {
                    bin("ofsim")
                        .args([
                            "campaign",
                            &n3,
                            "--runs",
                            "2",
                            "--quiet",
                            "--out",
                            out.to_str().unwrap(),
                        ])
                        .pre_exec(|| {
                            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                            let lim = libc::rlimit {
                                rlim_cur: 64,
                                rlim_max: 64,
                            };
                            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
                            Ok(())
                        })
                        .output()
                        .unwrap()
                };
                let kept = std::fs::read_to_string(&out).unwrap() == "old";
                let left: Vec<String> = entries(d)
                    .into_iter()
                    .filter(|e| e != "camp.json")
                    .collect();
                (o.status.code() == Some(3) && kept && left.is_empty())
                    .then_some(())
                    .ok_or_else(|| {
                        format!("exit {:?}, kept {kept}, left {left:?}", o.status.code())
                    })
            }),
        ),
    ]
}

/// The last lines of `log.csv` and `summary.json` agree (one run's files, not two runs').
fn consistent_run(dir: &Path) -> Result<(), String> {
    let log = std::fs::read_to_string(dir.join("log.csv")).map_err(|e| e.to_string())?;
    let s: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.join("summary.json")).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let last_t: f64 = log
        .lines()
        .last()
        .and_then(|l| l.split(',').next())
        .and_then(|t| t.parse().ok())
        .ok_or("no log rows")?;
    let flight = s["flight_time_s"].as_f64().ok_or("no flight time")?;
    ((flight - last_t).abs() < 0.05)
        .then_some(())
        .ok_or_else(|| format!("log ends at {last_t} s, summary says {flight} s"))
}

/// Kills and second writers.
fn writer_cases() -> Vec<Case> {
    vec![
        (
            "two writers of one run folder: one refused, the folder one run's",
            Box::new(|d: &Path| {
                let out = d.join("race");
                let args = |seed: &str| {
                    vec![
                        "fly".to_owned(),
                        scenario("noisy_tracking"),
                        "--out".into(),
                        out.display().to_string(),
                        "--no-plots".into(),
                        "--set".into(),
                        format!("seed={seed}"),
                    ]
                };
                for _ in 0..5 {
                    let a = bin("ofsim")
                        .args(args("1"))
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped())
                        .spawn()
                        .unwrap();
                    let b = bin("ofsim")
                        .args(args("2"))
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped())
                        .spawn()
                        .unwrap();
                    let (oa, ob) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
                    for o in [&oa, &ob] {
                        let err = String::from_utf8_lossy(&o.stderr);
                        let ok = o.status.code() == Some(0)
                            || (o.status.code() == Some(3) && err.contains("another process"));
                        if !ok {
                            return Err(format!("exit {:?}: {err}", o.status.code()));
                        }
                    }
                    consistent_run(&out)?;
                }
                Ok(())
            }),
        ),
        (
            "a kill during a report leaves the old report or the new one, whole",
            Box::new(|d: &Path| {
                let out = d.join("report");
                let report = |out: &Path| {
                    let mut c = bin("ofsim");
                    c.args(["report", "--quiet", "--out", out.to_str().unwrap()])
                        .stdout(Stdio::null())
                        .stderr(Stdio::null());
                    c
                };
                if !report(&out).status().unwrap().success() {
                    return Err("the first report failed".into());
                }
                let before = entries(&out);
                let old_md = std::fs::read(out.join("summary.md")).unwrap();
                for delay_ms in [300u64, 1500, 3000] {
                    let mut child = report(&out).spawn().unwrap();
                    std::thread::sleep(Duration::from_millis(delay_ms));
                    child.kill().unwrap();
                    child.wait().unwrap();
                    // The target is the old report, whole, or a new one, whole: never a mix.
                    let now = entries(&out);
                    if now != before {
                        return Err(format!(
                            "after a kill at {delay_ms} ms the report has {} entries, not {}",
                            now.len(),
                            before.len()
                        ));
                    }
                    let md = std::fs::read(out.join("summary.md")).unwrap();
                    let whole =
                        md == old_md || String::from_utf8_lossy(&md).contains("vision in the loop");
                    if !whole {
                        return Err("summary.md is not a whole report's".into());
                    }
                    for run in ["tracking", "noisy_tracking", "constant_flow"] {
                        consistent_run(&out.join(run))?;
                    }
                }
                // The next writer removes what the killed ones left beside the target.
                if !report(&out).status().unwrap().success() {
                    return Err("the report after the kills failed".into());
                }
                let stale: Vec<String> = entries(d)
                    .into_iter()
                    .filter(|e| e.contains("staging") || e.contains(".old-"))
                    .collect();
                stale
                    .is_empty()
                    .then_some(())
                    .ok_or_else(|| format!("left {stale:?}"))
            }),
        ),
        (
            "a recording over an older, longer one leaves none of its frames",
            Box::new(|d: &Path| {
                let out = d.join("rec");
                let rec = |frames: &str| {
                    run(
                        "ofvision",
                        &[
                            "record",
                            &scenario("seq_descent"),
                            "--out",
                            out.to_str().unwrap(),
                            "--start-s",
                            "3",
                            "--frames",
                            frames,
                        ],
                    )
                };
                if !rec("12").status.success() || !rec("5").status.success() {
                    return Err("a recording failed".into());
                }
                let frames = std::fs::read_dir(out.join("frames")).unwrap().count();
                let rows = std::fs::read_to_string(out.join("frames.csv"))
                    .unwrap()
                    .lines()
                    .count()
                    - 1;
                (frames == 5 && rows == 5)
                    .then_some(())
                    .ok_or_else(|| format!("{frames} frames, {rows} rows"))
            }),
        ),
    ]
}

#[test]
fn every_hostile_input_class_gets_a_clear_error_and_loses_nothing() {
    let cases: Vec<Case> = [
        scenario_cases(),
        flag_cases(),
        input_file_cases(),
        outcome_cases(),
        output_cases(),
        writer_cases(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let mut failed = Vec::new();
    for (name, case) in &cases {
        let dir = tempfile::tempdir().unwrap();
        if let Err(e) = case(dir.path()) {
            failed.push(format!("{name}: {e}"));
        }
    }
    println!(
        "hostile input: {} cases tried, {} passed",
        cases.len(),
        cases.len() - failed.len()
    );
    assert!(
        failed.is_empty(),
        "{} failed:\n{}",
        failed.len(),
        failed.join("\n")
    );
}
