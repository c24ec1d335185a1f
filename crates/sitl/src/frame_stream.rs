//! The camera's frames to the companion computer: a vision layer for the simulator that draws
//! each whole frame and streams it ([`offrame::wire`]) to the one client connected to a TCP
//! port, stamped with its exposure on the autopilot's clock (the simulation time). A writer
//! thread sends the newest frame; one it had no time for is dropped (counted), so the
//! simulation never waits on the network.

use offrame::wire::{write_frame, WireFrame};
use offrame::{FrameReport, FrameRequest, FrameSource, FrameVision};
use ofio::View;
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};

/// The shared newest frame.
#[derive(Debug, Default)]
pub struct Outbox {
    frame: Mutex<Option<WireFrame>>,
    ready: Condvar,
    /// Frames sent.
    pub sent: AtomicU64,
    /// Frames dropped before they could be sent.
    pub dropped: AtomicU64,
}

/// The vision layer that streams.
pub struct FrameStreamer {
    outbox: Arc<Outbox>,
    /// Stop sending from this simulation time on (a fault test: the camera dies), s.
    pub stop_at_s: Option<f64>,
    /// Time spent drawing frames, s.
    pub render_s: f64,
    /// Frames drawn.
    pub rendered: u64,
    /// The longest a frame took to draw, s.
    pub render_max_s: f64,
}

impl FrameStreamer {
    /// Listen on `addr` (`127.0.0.1:5600`) and stream to the client that connects.
    pub fn listen(addr: &str, stop: Arc<AtomicBool>) -> std::io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        let outbox = Arc::new(Outbox::default());
        let out = outbox.clone();
        std::thread::spawn(move || {
            for conn in listener.incoming() {
                let Ok(mut s) = conn else { continue };
                let _ = s.set_nodelay(true);
                loop {
                    let frame = {
                        let Ok(mut g) = out.frame.lock() else { return };
                        while g.is_none() && !stop.load(Ordering::Relaxed) {
                            g = match out
                                .ready
                                .wait_timeout(g, std::time::Duration::from_millis(100))
                            {
                                Ok((g, _)) => g,
                                Err(_) => return,
                            };
                        }
                        g.take()
                    };
                    let Some(f) = frame else { return };
                    if write_frame(&mut s, &f).is_err() {
                        break;
                    }
                    out.sent.fetch_add(1, Ordering::Relaxed);
                }
            }
        });
        Ok(Self {
            outbox,
            stop_at_s: None,
            render_s: 0.0,
            rendered: 0,
            render_max_s: 0.0,
        })
    }

    /// A streamer whose frames the caller takes from its outbox ([`Outbox::take`]): no
    /// network (lockstep with a companion, `crate::run_lockstep`).
    pub fn to_outbox() -> Self {
        Self {
            outbox: Arc::new(Outbox::default()),
            stop_at_s: None,
            render_s: 0.0,
            rendered: 0,
            render_max_s: 0.0,
        }
    }

    /// The counters.
    pub fn outbox(&self) -> Arc<Outbox> {
        self.outbox.clone()
    }
}

impl Outbox {
    /// The newest frame, if one was drawn since the last take (counted as sent).
    pub fn take(&self) -> Option<WireFrame> {
        let f = self.frame.lock().ok().and_then(|mut g| g.take());
        if f.is_some() {
            self.sent.fetch_add(1, Ordering::Relaxed);
        }
        f
    }
}

impl FrameVision for FrameStreamer {
    fn frame(&mut self, req: &FrameRequest, source: &mut dyn FrameSource) -> FrameReport {
        if self.stop_at_s.is_some_and(|t| req.t_s >= t) {
            return FrameReport::default();
        }
        let whole = View::whole(req.image_px.0, req.image_px.1);
        let t0 = std::time::Instant::now();
        let drawn = source.view(&whole);
        let took = t0.elapsed().as_secs_f64();
        self.render_s += took;
        self.render_max_s = self.render_max_s.max(took);
        self.rendered += 1;
        if let Some(image) = drawn {
            let frame = WireFrame {
                exposure_us: (req.t_s * 1e6).round() as u64,
                image,
            };
            if let Ok(mut g) = self.outbox.frame.lock() {
                if g.replace(frame).is_some() {
                    self.outbox.dropped.fetch_add(1, Ordering::Relaxed);
                }
                self.outbox.ready.notify_one();
            }
        }
        FrameReport::default()
    }
}
