//! The run's log: `steps.csv` (every controller step: the state, ofcore's command and status,
//! the setpoint sent if any), `frames.csv` (every frame measured) and `run.mcap` (both, for
//! Foxglove and any MCAP reader: [`crate::mcap_log`]), in a folder that is whole
//! or absent: written into a staging folder and moved into place when the run ends
//! (`ofio::output::StagedDir`), so that a killed runtime never leaves a log that looks complete.

use crate::mcap_log::McapLog;
pub use crate::rows::{FrameRow, StepRow};
use ofio::output::StagedDir;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// The log (or none).
pub struct Log {
    inner: Option<(StagedDir, BufWriter<File>, BufWriter<File>, McapLog)>,
}

fn opt<T: std::fmt::Display>(x: Option<T>) -> String {
    x.map_or_else(String::new, |x| x.to_string())
}

impl Log {
    /// No log.
    pub fn none() -> Self {
        Self { inner: None }
    }

    /// A log that lands in `dir` when the run ends.
    pub fn create(dir: &Path) -> Result<Self, String> {
        let staged = StagedDir::create(dir).map_err(|e| e.to_string())?;
        let open = |name: &str, header: &str| -> Result<BufWriter<File>, String> {
            let mut w =
                BufWriter::new(File::create(staged.path().join(name)).map_err(|e| e.to_string())?);
            writeln!(w, "{header}").map_err(|e| e.to_string())?;
            Ok(w)
        };
        let steps = open("steps.csv", "t_s,state,thrust_n,roll_sp_rad,pitch_sp_rad,yaw_sp_rad,wx_ned_1_s,wy_ned_1_s,wz_ned_1_s,fallback,rejected,kappa_1_m,sent_qw,sent_qx,sent_qy,sent_qz,sent_thrust,measurement_age_ms,flow_z_from_height,flow_from_target")?;
        let frames = open("frames.csv", "t_s,exposure_us,arrival_to_measured_ms,views_ms,estimate_ms,detect_ms,flow_quality,flow_failure,target_u_px,target_v_px,target_confidence,target_miss,pad_height_m,obstacles,obstacles_measured")?;
        let mcap = McapLog::create(&staged.path().join("run.mcap"))?;
        Ok(Self {
            inner: Some((staged, steps, frames, mcap)),
        })
    }

    /// A step's row.
    pub fn step(&mut self, r: &StepRow) {
        let Some((_, w, _, mcap)) = &mut self.inner else {
            return;
        };
        mcap.step(r);
        let [a, b, c] = r.attitude_sp_rad;
        let [x, y, z] = r.w_ned_1_s;
        let sent = r.sent.map_or_else(
            || ",,,,".to_owned(),
            |s| {
                let [qw, qx, qy, qz] = s.q_wxyz;
                format!("{qw},{qx},{qy},{qz},{}", s.thrust)
            },
        );
        let _ = writeln!(
            w,
            "{:.4},{},{},{a},{b},{c},{x},{y},{z},{},{},{},{sent},{},{},{}",
            r.t_s,
            r.state,
            r.thrust_n,
            r.fallback,
            r.rejected,
            r.kappa_1_m,
            opt(r.measurement_age_ms.map(|a| format!("{a:.3}"))),
            u8::from(r.flow_z_from_height),
            u8::from(r.flow_from_target)
        );
    }

    /// A frame's row.
    pub fn frame(&mut self, r: &FrameRow) {
        let Some((_, _, w, mcap)) = &mut self.inner else {
            return;
        };
        mcap.frame(r);
        let failure = r
            .flow_failure
            .as_deref()
            .unwrap_or("")
            .replace([',', '\n'], ";");
        let miss = r
            .target_miss
            .as_deref()
            .unwrap_or("")
            .replace([',', '\n'], ";");
        let _ = writeln!(
            w,
            "{:.4},{},{:.3},{:.3},{:.3},{:.3},{},{failure},{},{},{},{miss},{},{},{}",
            r.t_s,
            r.exposure_us,
            r.arrival_to_measured_ms,
            r.views_ms,
            r.estimate_ms,
            r.detect_ms,
            opt(r.flow_quality),
            opt(r.target_px.map(|p| p.0)),
            opt(r.target_px.map(|p| p.1)),
            opt(r.target_confidence),
            opt(r.pad_height_m),
            r.obstacles,
            r.obstacles_measured,
        );
    }

    /// Whether a log is written.
    pub fn enabled(&self) -> bool {
        self.inner.is_some()
    }

    /// An input as it came in, at `t_s` (our clock): into `run.mcap` only.
    pub fn input(&mut self, t_s: f64, input: &crate::mcap_log::Input<'_>) {
        if let Some((_, _, _, mcap)) = &mut self.inner {
            mcap.input(t_s, input);
        }
    }

    /// Flush and move the folder into place.
    pub fn finish(&mut self) {
        if let Some((staged, mut a, mut b, mcap)) = self.inner.take() {
            if a.flush().is_ok() && b.flush().is_ok() && mcap.finish().is_ok() {
                drop((a, b));
                let _ = staged.commit();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setpoint::Setpoint;
    use ofcore::controller::{Controller, ControllerParams, Measurements, Mode};

    #[test]
    #[allow(clippy::panic)]
    fn the_log_folder_appears_whole_when_the_run_ends() {
        let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let dir = tmp.path().join("rt");
        let mut log = Log::create(&dir).unwrap_or_else(|e| panic!("{e}"));
        let mut ctrl =
            Controller::<8>::new(ControllerParams::paper()).unwrap_or_else(|e| panic!("{e:?}"));
        let out = ctrl.update(&Measurements::none(), Mode::Tracking, 0.01);
        let sent = Setpoint {
            q_wxyz: [1.0, 0.0, 0.0, 0.0],
            thrust: 0.5,
        };
        log.step(&StepRow::of(0.01, "standby", &out, None, None));
        log.step(&StepRow::of(0.02, "active", &out, Some(sent), Some(12.5)));
        log.frame(&FrameRow {
            t_s: 0.015,
            exposure_us: 15_000,
            arrival_to_measured_ms: 3.5,
            views_ms: 0.5,
            estimate_ms: 0.9,
            detect_ms: 2.1,
            flow_quality: Some(120),
            flow_failure: None,
            target_px: Some((-12.5, 40.25)),
            target_confidence: Some(1.0),
            target_miss: None,
            pad_height_m: Some(3.25),
            obstacles: 1,
            obstacles_measured: 1,
        });
        log.input(
            0.016,
            &crate::mcap_log::Input::Attitude {
                time_boot_ms: 14,
                q_wxyz: [1.0, 0.0, 0.0, 0.0],
                rates_rad_s: [0.0, 0.25, 0.0],
            },
        );
        let section =
            ofio::GrayImage::from_raw(2, 2, vec![0, 1, 2, 255]).unwrap_or_else(|e| panic!("{e:?}"));
        let input = crate::mcap_log::Input::Section {
            exposure_us: 15_000,
            image: &section,
        };
        log.input(0.016, &input);
        // Not there while the run goes on
        assert!(!dir.exists());
        log.finish();
        let steps = std::fs::read_to_string(dir.join("steps.csv")).unwrap_or_default();
        assert_eq!(steps.lines().count(), 3, "{steps}");
        assert!(steps
            .lines()
            .nth(2)
            .is_some_and(|l| l.ends_with(",12.500,0,0")));
        let frames = std::fs::read_to_string(dir.join("frames.csv")).unwrap_or_default();
        assert!(frames
            .lines()
            .nth(1)
            .is_some_and(|l| l.ends_with(",-12.5,40.25,1,,3.25,1,1")));
        // The MCAP file: the same rows, and the attitude of the one setpoint sent
        let bytes = std::fs::read(dir.join("run.mcap")).unwrap_or_default();
        let mut seen = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{e}")) {
            let m = m.unwrap_or_else(|e| panic!("{e}"));
            let v: serde_json::Value =
                serde_json::from_slice(&m.data).unwrap_or_else(|e| panic!("{e}"));
            seen.push((m.channel.topic.clone(), m.log_time, v));
        }
        let topics: Vec<&str> = seen.iter().map(|(t, _, _)| t.as_str()).collect();
        assert_eq!(
            topics,
            [
                "/runtime/step",
                "/runtime/step",
                "/setpoint/attitude",
                "/runtime/frame",
                "/input/attitude",
                "/camera/section"
            ]
        );
        assert_eq!(seen[4].2["rates_rad_s"]["y"], 0.25);
        assert_eq!(seen[5].2["data"], "AAEC/w==", "0, 1, 2, 255 in base64");
        assert_eq!(seen[5].2["timestamp"]["nsec"], 15_000_000);
        assert_eq!(seen[1].1, 20_000_000);
        assert_eq!(seen[0].2["sent"], serde_json::Value::Null);
        assert_eq!(seen[1].2["sent"]["thrust"], 0.5);
        assert_eq!(seen[1].2["measurement_age_ms"], 12.5);
        assert_eq!(seen[2].2["w"], 1.0);
        assert_eq!(seen[3].2["target_px"]["v"], 40.25);
        assert_eq!(seen[3].2["flow_quality"], 120);
    }
}
