//! ofrt as the [`Companion`] of a lockstep flight: the runtime on a manual clock that is the
//! simulation's time, stepped 1 ms a pass between the autopilot's controller steps.

use crate::Companion;
use mavlink::dialects::common::MavMessage;
use mavlink::MavHeader;
use offrame::wire::WireFrame;
use ofrt::frames::{Frame, Stamp};
use ofrt::log::Log;
use ofrt::{Clock, RunReport, Runtime, RuntimeConfig, Script};
use std::time::Duration;

/// The runtime's pass: 1 ms of its clock.
pub const PASS: Duration = Duration::from_millis(1);

/// ofrt, driven in lockstep.
pub struct Ofrt {
    rt: Runtime,
    script: Script,
    clock: Clock,
}

impl Ofrt {
    /// The runtime of `cfg` (its `link.url` and `camera.source` unused), logging into `log`.
    pub fn new(cfg: RuntimeConfig, log: Log) -> Result<Self, ofrt::runtime::StartError> {
        let clock = Clock::manual();
        let (rt, script) = Runtime::scripted(cfg, log, clock.clone())?;
        Ok(Self { rt, script, clock })
    }

    /// End the runtime's run (its log folder written): what it did.
    pub fn finish(self) -> RunReport {
        self.rt.finish()
    }
}

impl Companion for Ofrt {
    fn step(
        &mut self,
        t_s: f64,
        from_autopilot: Vec<MavMessage>,
        frame: Option<WireFrame>,
    ) -> Vec<MavMessage> {
        // The runtime's passes between the last step and this one, 1 ms apart.
        let now = Duration::from_millis((t_s.max(0.0) * 1e3).round() as u64);
        while self.clock.now() + PASS <= now {
            self.rt.step();
            self.clock.sleep(PASS);
        }
        // What the autopilot sent arrives now, and the pass at this step reads it (a full
        // queue drops, as the link's does); the runtime's messages reach the autopilot at its
        // next step.
        let h = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        for m in from_autopilot {
            let _ = self.script.to_runtime.try_send((h, m));
        }
        if let Some(f) = frame {
            self.script.frames.put(Frame {
                exposure: Stamp::Autopilot(f.exposure_us),
                arrival: self.clock.now(),
                image: f.image,
            });
        }
        self.rt.step();
        self.clock.sleep(PASS);
        self.script
            .from_runtime
            .try_iter()
            .map(|(_, m)| m)
            .collect()
    }
}
