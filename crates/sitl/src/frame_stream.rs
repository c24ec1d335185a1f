//! The camera's frames to the companion computer: a vision layer for the simulator that draws
//! each whole frame and streams it ([`offrame::wire`]) to the one client connected to a TCP
//! port, stamped with its exposure on the autopilot's clock (the simulation time). A writer
//! thread sends the newest frame; one it had no time for is dropped (counted), so the
//! simulation never waits on the network.
//!
//! A frame is drawn as the simulation reaches its exposure, which in real time is ahead of
//! the wall clock (the simulation waits for the wall clock at the autopilot's step). It is
//! staged, and released to the writer by the autopilot's step ([`Outbox::release`]) once that
//! step has sent the IMU of the exposure: as on a vehicle, where a frame is read out after its
//! exposure and the autopilot's IMU of that instant is already on the link. Streamed as soon
//! as drawn, each frame reached the companion before the IMU of its exposure, by a controller
//! step and by however long the simulation's thread then slept; on a loaded machine that
//! outlasted the runtime's wait for the IMU, and the frame's flow was lost.

use offrame::wire::{write_frame, WireFrame};
use offrame::{FrameReport, FrameRequest, FrameSource, FrameVision};
use ofio::View;
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};

/// The shared newest frame.
#[derive(Debug, Default)]
pub struct Outbox {
    /// Drawn, not yet released (its exposure's IMU not yet sent).
    staged: Mutex<Option<WireFrame>>,
    /// Released: the writer's (or, in lockstep, the companion's) to take.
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
    /// Listen on `addr` (`127.0.0.1:5600`) and stream to the client that connects each frame
    /// released ([`Outbox::release`]).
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

    /// A streamer whose frames the caller releases ([`Outbox::release`]) and takes
    /// ([`Outbox::take`]) from its outbox: no network (lockstep with a companion,
    /// `crate::run_lockstep`).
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
    /// The staged frame, if any, to the writer: the autopilot's step calls it once it has
    /// sent the IMU of the step's instant. A released frame not yet sent is dropped (counted).
    pub fn release(&self) {
        let Some(frame) = self.staged.lock().ok().and_then(|mut g| g.take()) else {
            return;
        };
        self.put(&self.frame, frame);
        self.ready.notify_one();
    }

    /// `frame` into `slot`, the one it replaces counted as dropped.
    fn put(&self, slot: &Mutex<Option<WireFrame>>, frame: WireFrame) {
        if let Ok(mut g) = slot.lock() {
            if g.replace(frame).is_some() {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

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
            self.outbox.put(&self.outbox.staged, frame);
        }
        FrameReport::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ofio::GrayImage;

    /// A camera whose every view is a black image of the view's size.
    struct Black;

    impl FrameSource for Black {
        fn section(&mut self) -> GrayImage {
            GrayImage::new(1, 1)
        }
        fn view(&mut self, view: &View) -> Option<GrayImage> {
            Some(GrayImage::new(view.width, view.height))
        }
    }

    fn draw(streamer: &mut FrameStreamer, t_s: f64) {
        let req = FrameRequest {
            t_s,
            flow: false,
            target: false,
            obstacles: false,
            interval_s: 0.04,
            omega_body_rad_s: [0.0; 3],
            f_px: 300.0,
            image_px: (4, 3),
            lens: None,
        };
        streamer.frame(&req, &mut Black);
    }

    #[test]
    fn a_frame_is_out_only_once_released_and_an_unsent_one_is_dropped_and_counted() {
        let mut streamer = FrameStreamer::to_outbox();
        let outbox = streamer.outbox();
        draw(&mut streamer, 0.04);
        assert!(outbox.take().is_none(), "out before its IMU");
        outbox.release();
        let f = outbox
            .take()
            .map(|f| (f.exposure_us, f.image.width, f.image.height));
        assert_eq!(f, Some((40_000, 4, 3)), "released");
        assert!(outbox.take().is_none());
        // Drawn twice between releases (a camera faster than the autopilot's steps), then
        // released twice without a take: the newest goes out, the two others are counted.
        draw(&mut streamer, 0.08);
        draw(&mut streamer, 0.12);
        outbox.release();
        draw(&mut streamer, 0.16);
        outbox.release();
        assert_eq!(outbox.take().map(|f| f.exposure_us), Some(160_000));
        assert_eq!(outbox.dropped.load(Ordering::Relaxed), 2);
        assert_eq!(outbox.sent.load(Ordering::Relaxed), 2);
    }
}
