//! What a run writes: a CSV log (one row per logged step, columns named with frame and unit)
//! and a JSON summary, each file atomically (ofio's `write_atomic`).

use crate::frames::{VisionRow, VISION_COLUMNS};
use crate::metrics::Summary;
use crate::provenance::{Provenance, Stamped};
use crate::vehicle::V3;
use ofio::output::{write_atomic, OutputError};
use std::fmt;
use std::path::Path;

/// One logged sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// Time, s.
    pub t_s: f64,
    /// Position, NED, m.
    pub pos_ned_m: V3,
    /// Velocity, NED, m/s.
    pub vel_ned_m_s: V3,
    /// Attitude (roll, pitch, yaw), rad.
    pub rpy_rad: V3,
    /// Attitude setpoint (roll, pitch, yaw), rad.
    pub rpy_sp_rad: V3,
    /// Body rates, rad/s.
    pub omega_body_rad_s: V3,
    /// Thrust (actuator), N.
    pub thrust_n: f64,
    /// True flow `-v/d`, NED, 1/s.
    pub w_true_ned_1_s: V3,
    /// The flow the controller used (filtered, less the bias estimate), NED, 1/s.
    pub w_used_ned_1_s: V3,
    /// The latest raw `w*` of eq (28) before the filter, NED, 1/s (frame-based flow only).
    pub w_raw_ned_1_s: Option<V3>,
    /// `gamma` of obstacle slot 0.
    pub gamma0: Option<f64>,
    /// Target pixel, from the principal point.
    pub target_px: Option<(f64, f64)>,
    /// The flow-bias estimate the controller subtracted, NED, 1/s.
    pub flow_bias_ned_1_s: V3,
    /// Each obstacle slot's direction (unit, NED) while the controller measures or holds it
    /// (not a CSV column: for the MCAP's obstacle bearings).
    pub obstacle_dirs_ned: [Option<V3>; crate::scenario::CAPACITY],
}

/// A column: its name and its value in a row (`None`: an empty cell).
type Column = (&'static str, fn(&LogRow) -> Option<f64>);

/// The CSV columns, in order, each with the value it writes: the header and the rows come from
/// this one table.
pub const COLUMNS: &[Column] = &[
    ("t_s", |r| Some(r.t_s)),
    ("x_ned_m", |r| Some(r.pos_ned_m.x)),
    ("y_ned_m", |r| Some(r.pos_ned_m.y)),
    ("z_ned_m", |r| Some(r.pos_ned_m.z)),
    ("vx_ned_m_s", |r| Some(r.vel_ned_m_s.x)),
    ("vy_ned_m_s", |r| Some(r.vel_ned_m_s.y)),
    ("vz_ned_m_s", |r| Some(r.vel_ned_m_s.z)),
    ("roll_rad", |r| Some(r.rpy_rad.x)),
    ("pitch_rad", |r| Some(r.rpy_rad.y)),
    ("yaw_rad", |r| Some(r.rpy_rad.z)),
    ("roll_sp_rad", |r| Some(r.rpy_sp_rad.x)),
    ("pitch_sp_rad", |r| Some(r.rpy_sp_rad.y)),
    ("yaw_sp_rad", |r| Some(r.rpy_sp_rad.z)),
    ("p_body_rad_s", |r| Some(r.omega_body_rad_s.x)),
    ("q_body_rad_s", |r| Some(r.omega_body_rad_s.y)),
    ("r_body_rad_s", |r| Some(r.omega_body_rad_s.z)),
    ("thrust_n", |r| Some(r.thrust_n)),
    ("wx_true_ned_1_s", |r| Some(r.w_true_ned_1_s.x)),
    ("wy_true_ned_1_s", |r| Some(r.w_true_ned_1_s.y)),
    ("wz_true_ned_1_s", |r| Some(r.w_true_ned_1_s.z)),
    ("wx_used_ned_1_s", |r| Some(r.w_used_ned_1_s.x)),
    ("wy_used_ned_1_s", |r| Some(r.w_used_ned_1_s.y)),
    ("wz_used_ned_1_s", |r| Some(r.w_used_ned_1_s.z)),
    ("wx_raw_ned_1_s", |r| r.w_raw_ned_1_s.map(|w| w.x)),
    ("wy_raw_ned_1_s", |r| r.w_raw_ned_1_s.map(|w| w.y)),
    ("wz_raw_ned_1_s", |r| r.w_raw_ned_1_s.map(|w| w.z)),
    ("gamma0", |r| r.gamma0),
    ("target_u_px", |r| r.target_px.map(|p| p.0)),
    ("target_v_px", |r| r.target_px.map(|p| p.1)),
    ("bx_flow_bias_ned_1_s", |r| Some(r.flow_bias_ned_1_s.x)),
    ("by_flow_bias_ned_1_s", |r| Some(r.flow_bias_ned_1_s.y)),
    ("bz_flow_bias_ned_1_s", |r| Some(r.flow_bias_ned_1_s.z)),
];

/// The column names, in order.
pub fn column_names() -> impl Iterator<Item = &'static str> {
    COLUMNS.iter().map(|(name, _)| *name)
}

/// The log as CSV text.
pub fn log_csv(rows: &[LogRow]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(column_names())?;
    for r in rows {
        w.write_record(
            COLUMNS
                .iter()
                .map(|(_, value)| value(r).map_or_else(String::new, |v| format!("{v}"))),
        )?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Why a run's files could not be written.
#[derive(Debug)]
pub enum WriteError {
    /// The log or the summary could not be encoded.
    Encode(String),
    /// A file could not be written.
    Output(OutputError),
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Encode(e) => write!(f, "cannot encode the run's files: {e}"),
            Self::Output(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for WriteError {}

impl From<OutputError> for WriteError {
    fn from(e: OutputError) -> Self {
        Self::Output(e)
    }
}

/// The vision log (one row per camera frame, [`crate::frames::VISION_COLUMNS`]) as CSV text.
pub fn vision_csv(rows: &[VisionRow]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(VISION_COLUMNS)?;
    for (k, r) in rows.iter().enumerate() {
        w.write_record(r.cells(k))?;
    }
    w.into_inner().map_err(|e| csv::Error::from(e.into_error()))
}

/// Write `vision.csv` of a run into `dir`.
pub fn write_vision_log(dir: &Path, rows: &[VisionRow]) -> Result<(), WriteError> {
    let csv = vision_csv(rows).map_err(|e| WriteError::Encode(e.to_string()))?;
    write_atomic(&dir.join("vision.csv"), &csv)?;
    Ok(())
}

/// `summary.json`'s bytes: the summary, then its `provenance`.
pub fn summary_json(summary: &Summary, provenance: &Provenance) -> serde_json::Result<Vec<u8>> {
    serde_json::to_vec_pretty(&Stamped {
        value: summary,
        provenance,
    })
}

/// Write `log.csv` and `summary.json` (the summary, then its `provenance`) of a run into `dir`.
pub fn write_run(
    dir: &Path,
    rows: &[LogRow],
    summary: &Summary,
    provenance: &Provenance,
) -> Result<(), WriteError> {
    let csv = log_csv(rows).map_err(|e| WriteError::Encode(e.to_string()))?;
    write_atomic(&dir.join("log.csv"), &csv)?;
    let json = summary_json(summary, provenance).map_err(|e| WriteError::Encode(e.to_string()))?;
    write_atomic(&dir.join("summary.json"), &json)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_and_every_row_have_one_cell_per_column() {
        let row = LogRow {
            t_s: 0.5,
            pos_ned_m: V3::new(1.0, 2.0, -3.0),
            vel_ned_m_s: V3::zeros(),
            rpy_rad: V3::zeros(),
            rpy_sp_rad: V3::zeros(),
            omega_body_rad_s: V3::zeros(),
            thrust_n: 921.0,
            w_true_ned_1_s: V3::zeros(),
            w_used_ned_1_s: V3::zeros(),
            w_raw_ned_1_s: None,
            gamma0: Some(0.25),
            target_px: None,
            flow_bias_ned_1_s: V3::zeros(),
            obstacle_dirs_ned: [None; crate::scenario::CAPACITY],
        };
        let text = String::from_utf8(log_csv(&[row]).unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let n = COLUMNS.len();
        assert!(lines.iter().all(|l| l.split(',').count() == n));
        assert!(lines[1].starts_with("0.5,1,2,-3,"));
        // w_raw empty, gamma0 present, target empty.
        let cells: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(&cells[23..29], ["", "", "", "0.25", "", ""]);
    }
}
