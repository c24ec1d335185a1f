//! What a run writes: a CSV log (one row per logged step, columns named with frame and unit)
//! and a JSON summary. Files are written to a temporary name and renamed into place, so that a
//! crash or Ctrl-C never leaves a half-written file where a good one was.

use crate::sim::{LogRow, Summary};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The CSV columns, in order.
pub const COLUMNS: &[&str] = &[
    "t_s",
    "x_ned_m",
    "y_ned_m",
    "z_ned_m",
    "vx_ned_m_s",
    "vy_ned_m_s",
    "vz_ned_m_s",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "roll_sp_rad",
    "pitch_sp_rad",
    "yaw_sp_rad",
    "p_body_rad_s",
    "q_body_rad_s",
    "r_body_rad_s",
    "thrust_n",
    "wx_true_ned_1_s",
    "wy_true_ned_1_s",
    "wz_true_ned_1_s",
    "wx_used_ned_1_s",
    "wy_used_ned_1_s",
    "wz_used_ned_1_s",
    "wx_raw_ned_1_s",
    "wy_raw_ned_1_s",
    "wz_raw_ned_1_s",
    "gamma0",
    "target_u_px",
    "target_v_px",
    "bx_flow_bias_ned_1_s",
    "by_flow_bias_ned_1_s",
    "bz_flow_bias_ned_1_s",
];

/// Write `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp: PathBuf = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

fn opt(x: Option<f64>) -> String {
    x.map_or_else(String::new, |v| format!("{v}"))
}

/// The log as CSV text.
pub fn log_csv(rows: &[LogRow]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(COLUMNS)?;
    for r in rows {
        let v = |x: f64| format!("{x}");
        let mut rec: Vec<String> = vec![v(r.t_s)];
        for vec in [
            &r.pos_ned_m,
            &r.vel_ned_m_s,
            &r.rpy_rad,
            &r.rpy_sp_rad,
            &r.omega_body_rad_s,
        ] {
            rec.extend(vec.iter().map(|x| v(*x)));
        }
        rec.push(v(r.thrust_n));
        rec.extend(r.w_true_ned_1_s.iter().map(|x| v(*x)));
        rec.extend(r.w_used_ned_1_s.iter().map(|x| v(*x)));
        for i in 0..3 {
            rec.push(opt(r.w_raw_ned_1_s.map(|w| w[i])));
        }
        rec.push(opt(r.gamma0));
        rec.push(opt(r.target_px.map(|p| p.0)));
        rec.push(opt(r.target_px.map(|p| p.1)));
        rec.extend(r.flow_bias_ned_1_s.iter().map(|x| v(*x)));
        w.write_record(&rec)?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Write `log.csv` and `summary.json` of a run into `dir`.
pub fn write_run(dir: &Path, rows: &[LogRow], summary: &Summary) -> Result<(), String> {
    let csv = log_csv(rows).map_err(|e| format!("log: {e}"))?;
    write_atomic(&dir.join("log.csv"), &csv)
        .map_err(|e| format!("{}: {e}", dir.join("log.csv").display()))?;
    let json = serde_json::to_vec_pretty(summary).map_err(|e| format!("summary: {e}"))?;
    write_atomic(&dir.join("summary.json"), &json)
        .map_err(|e| format!("{}: {e}", dir.join("summary.json").display()))
}
