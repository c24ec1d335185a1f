//! The `ofsim` command line: it flies a scenario and writes its files; bad input gets a clear
//! error naming where and why, and a non-zero exit.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn scenarios() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios")
}

fn ofsim(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ofsim"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn fly_writes_the_log_the_summary_and_a_figure() {
    let out = std::env::temp_dir().join(format!("ofsim-cli-{}", std::process::id()));
    let sc = scenarios().join("tracking.toml");
    let (code, stdout, stderr) = ofsim(&[
        "fly",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "sim.t_max_s=60",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["exit"], "landed");
    for f in [
        "log.csv",
        "summary.json",
        "position_velocity.png",
        "position_velocity.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let header = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert!(header.starts_with("t_s,x_ned_m,y_ned_m,z_ned_m,vx_ned_m_s"));
    // The file says what made it: the version, and the scenario as flown (the --set applied),
    // complete enough to fly the same run again from the file alone.
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let p = &file["provenance"];
    assert!(p["version"].as_str().unwrap().contains("(git "), "{p}");
    assert_eq!(p["scenario"]["sim"]["t_max_s"], 60.0);
    let again: ofsim::scenario::Scenario = serde_json::from_value(p["scenario"].clone()).unwrap();
    let s = ofsim::sim::run(&again, None);
    assert_eq!(serde_json::to_value(&s).unwrap(), summary);
    std::fs::remove_dir_all(out).ok();
}

#[test]
fn bad_input_gets_a_clear_error() {
    let sc = scenarios().join("tracking.toml");
    let sc = sc.to_str().unwrap();
    let (code, _, err) = ofsim(&[
        "fly",
        sc,
        "--no-plots",
        "--out",
        "/tmp/ofsim-x",
        "--set",
        "controller.k_p_m_s=-1",
    ]);
    // The bad value came from the flag: the error names the flag, not the file.
    assert_eq!(code, 2);
    assert!(
        err.contains("--set `controller.k_p_m_s=-1`") && err.contains("`controller.k_p_m_s`"),
        "{err}"
    );
    let (code, _, err) = ofsim(&["fly", sc, "--set", "nonsense"]);
    assert_eq!(code, 2);
    assert!(err.contains("KEY=VALUE"), "{err}");
    let (code, _, err) = ofsim(&["fly", "/nonexistent/x.toml"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("/nonexistent/x.toml") && err.contains("cannot read"),
        "{err}"
    );
    let (code, _, err) = ofsim(&["sweep", sc, "--out", "/tmp/ofsim-x.csv"]);
    assert_eq!(code, 2);
    assert!(err.contains("no [sweep]"), "{err}");
    let fov = scenarios().join("fov_domain.toml");
    let (code, _, err) = ofsim(&[
        "sweep",
        fov.to_str().unwrap(),
        "--out",
        "/tmp/ofsim-x.csv",
        "--shard",
        "5/2",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("0 <= K < N"), "{err}");
    let bad = std::env::temp_dir().join(format!("ofsim-bad-{}.csv", std::process::id()));
    std::fs::write(&bad, "index,x0_ned_m\n1,oops\n").unwrap();
    let (code, _, err) = ofsim(&["merge", bad.to_str().unwrap(), "--out", "/tmp/ofsim-y.csv"]);
    assert_eq!(code, 2);
    assert!(
        err.contains(bad.to_str().unwrap()) && err.contains("line 2"),
        "{err}"
    );
    std::fs::remove_file(bad).ok();
}

/// A bound set to infinity (the innovation gate off) survives the JSON outputs: a sharded
/// campaign's parts carry it as `"inf"` (JSON has no infinity; `null` would not read back) and
/// merge, and the merged provenance says it.
#[test]
fn an_infinite_bound_survives_a_sharded_campaign() {
    let dir = tempfile::tempdir().unwrap();
    let sc = scenarios().join("noisy_tracking.toml");
    let set = "controller.validity.max_flow_innovation_1_s=inf";
    let mut parts = Vec::new();
    for k in 0..2 {
        let part = dir.path().join(format!("part-{k}.json"));
        let shard = format!("{k}/2");
        let (code, _, err) = ofsim(&[
            "campaign",
            sc.to_str().unwrap(),
            "--runs",
            "2",
            "--quiet",
            "--shard",
            &shard,
            "--set",
            set,
            "--out",
            part.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        parts.push(part);
    }
    let merged = dir.path().join("campaign.json");
    let (code, _, err) = ofsim(&[
        "campaign-merge",
        parts[0].to_str().unwrap(),
        parts[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&merged).unwrap()).unwrap();
    let gate = &json["provenance"]["scenario"]["controller"]["validity"]["max_flow_innovation_1_s"];
    assert_eq!(gate, "inf", "{gate}");
}
