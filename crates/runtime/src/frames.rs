//! Where frames come from, each on its own thread into a one-frame slot (the newest wins: a
//! frame the runtime had no time for is dropped and counted, never queued behind).
//!
//! * `stream:HOST:PORT`: the frame stream of [`offrame::wire`] (ofsitl's), stamped on the
//!   autopilot's clock; the thread reconnects when the stream ends.
//! * `folder:PATH`: a recorded-frame folder (`data/README.md`), played at its own times (a
//!   dry run), stamped on our clock; a frame that cannot be read is reported and skipped.
//! * `device:N`, `file:PATH`, `gst:PIPELINE`: OpenCV's VideoCapture (a V4L2 device, a video
//!   file, a GStreamer pipeline such as `udpsrc port=5600 ! application/x-rtp ! rtph264depay !
//!   avdec_h264 ! videoconvert ! appsink` for PX4's simulation cameras), stamped on our clock
//!   at arrival less `camera.capture_delay_s`.

use crate::clock::Clock;
use ofio::GrayImage;
use ofvision::recorded::RecordedErrorKind;
use opencv::prelude::*;
use std::net::TcpStream;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A frame's exposure time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stamp {
    /// µs on the autopilot's clock.
    Autopilot(u64),
    /// Our clock: the time since its start ([`Clock::now`]).
    Local(Duration),
}

/// A frame as it arrived.
#[derive(Debug, Clone)]
pub struct Frame {
    /// When it was exposed.
    pub exposure: Stamp,
    /// When it arrived here, on our clock ([`Clock::now`]).
    pub arrival: Duration,
    /// The image, 8-bit gray.
    pub image: GrayImage,
}

/// The slot the source thread fills and the runtime empties.
#[derive(Debug, Default)]
pub struct Slot {
    frame: Mutex<Option<Frame>>,
    /// Frames that arrived.
    pub arrived: AtomicU64,
    /// Frames overwritten before the runtime took them.
    pub dropped: AtomicU64,
    /// The source's last error, until the runtime takes it ([`Slot::take_error`]).
    pub error: Mutex<Option<String>>,
}

impl Slot {
    /// A frame arrives: it replaces one not yet taken (counted in [`Slot::dropped`]). The
    /// source threads put theirs; a caller with its own source puts its frames
    /// (the runtime's `scripted` constructor).
    pub fn put(&self, f: Frame) {
        self.arrived.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut g) = self.frame.lock() {
            if g.replace(f).is_some() {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// The newest frame, if one arrived since the last take.
    pub fn take(&self) -> Option<Frame> {
        self.frame.lock().ok().and_then(|mut g| g.take())
    }

    /// The source's error since the last take, if any.
    pub fn take_error(&self) -> Option<String> {
        self.error.lock().ok().and_then(|mut g| g.take())
    }

    fn fail(&self, e: String) {
        if let Ok(mut g) = self.error.lock() {
            *g = Some(e);
        }
    }
}

/// A source, parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// The frame stream.
    Stream(String),
    /// A recorded folder.
    Folder(PathBuf),
    /// VideoCapture on a device index.
    Device(i32),
    /// VideoCapture on a file.
    File(String),
    /// VideoCapture on a GStreamer pipeline.
    Gst(String),
}

impl std::str::FromStr for Source {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (kind, rest) = s.split_once(':').ok_or_else(|| {
            format!("`{s}` names no frame source (stream:, folder:, device:, file:, gst:)")
        })?;
        Ok(match kind {
            "stream" => Self::Stream(rest.into()),
            "folder" => Self::Folder(rest.into()),
            "device" => Self::Device(
                rest.parse()
                    .map_err(|_| format!("device `{rest}` is not an index"))?,
            ),
            "file" => Self::File(rest.into()),
            "gst" => Self::Gst(rest.into()),
            _ => {
                return Err(format!(
                    "`{kind}:` is no frame source (stream:, folder:, device:, file:, gst:)"
                ))
            }
        })
    }
}

/// Start the source's thread; it runs until `stop`. Frames are stamped on `clock` (a folder is
/// played at its own times in wall time, whatever the clock).
pub fn spawn(
    source: Source,
    capture_delay_s: f64,
    (slot, stop): (Arc<Slot>, Arc<AtomicBool>),
    clock: Clock,
) {
    let delay = Duration::from_secs_f64(capture_delay_s);
    std::thread::spawn(move || {
        use opencv::videoio::{VideoCapture, CAP_ANY, CAP_GSTREAMER};
        let (what, cap) = match source {
            Source::Stream(addr) => return stream(&addr, &slot, &stop, &clock),
            Source::Folder(dir) => return folder(&dir, &slot, &stop, &clock),
            Source::Device(i) => (format!("device {i}"), VideoCapture::new(i, CAP_ANY)),
            Source::File(p) => (format!("file `{p}`"), VideoCapture::from_file(&p, CAP_ANY)),
            Source::Gst(p) => (
                format!("pipeline `{p}`"),
                VideoCapture::from_file(&p, CAP_GSTREAMER),
            ),
        };
        capture(&what, cap, delay, (&slot, &stop), &clock);
    });
}

fn stream(addr: &str, slot: &Slot, stop: &AtomicBool, clock: &Clock) {
    // An address that names no socket never connects: an error, not a wait for the stream.
    if let Err(e) = std::net::ToSocketAddrs::to_socket_addrs(addr) {
        return slot.fail(format!("stream `{addr}` is no HOST:PORT: {e}"));
    }
    // Each time the stream cannot be reached it is said once, and retried: a run against a
    // wrong port got no frame and said nothing of why.
    let mut said = false;
    while !stop.load(Ordering::Relaxed) {
        let mut s = match TcpStream::connect(addr) {
            Ok(s) => s,
            Err(e) => {
                if !said {
                    slot.fail(format!(
                        "stream `{addr}`: cannot connect ({e}); retrying every 50 ms"
                    ));
                    said = true;
                }
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
        };
        said = false;
        let _ = s.set_read_timeout(Some(Duration::from_millis(500)));
        while !stop.load(Ordering::Relaxed) {
            match offrame::wire::read_frame(&mut s) {
                Ok(f) => slot.put(Frame {
                    exposure: Stamp::Autopilot(f.exposure_us),
                    arrival: clock.now(),
                    image: f.image,
                }),
                Err(offrame::wire::WireError::Io(e))
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => {
                    slot.fail(e.to_string());
                    break;
                }
            }
        }
    }
}

fn folder(dir: &std::path::Path, slot: &Slot, stop: &AtomicBool, clock: &Clock) {
    let mut seq = match ofvision::recorded::Sequence::open(dir) {
        Ok(s) => s,
        Err(e) => return slot.fail(e.to_string()),
    };
    let t0 = Instant::now();
    let first = seq.rows.first().map_or(0.0, |r| r.t_s);
    for i in 0..seq.rows.len() {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let t = seq.rows.get(i).map_or(0.0, |r| r.t_s) - first;
        let due = Duration::try_from_secs_f64(t.max(0.0)).ok();
        if let Some(wait) = due.and_then(|d| d.checked_sub(t0.elapsed())) {
            std::thread::sleep(wait);
        }
        match seq.frame(i) {
            Ok(image) => {
                let now = clock.now();
                slot.put(Frame {
                    exposure: Stamp::Local(now),
                    arrival: now,
                    image,
                });
            }
            // A frame of its own that cannot be read is a frame lost, as a camera loses one;
            // a video that ends, or a folder that fails, ends the source.
            Err(e) if e.is_frame_local() && !matches!(e.kind, RecordedErrorKind::Video(_)) => {
                slot.fail(e.to_string());
            }
            Err(e) => return slot.fail(e.to_string()),
        }
    }
}

/// Frames from `cap` (`what` names it in errors) until `stop` or its end.
fn capture(
    what: &str,
    cap: opencv::Result<opencv::videoio::VideoCapture>,
    delay: Duration,
    (slot, stop): (&Slot, &AtomicBool),
    clock: &Clock,
) {
    let mut cap = match cap {
        Ok(c) if c.is_opened().unwrap_or(false) => c,
        Ok(_) => return slot.fail(format!("{what}: OpenCV could not open the capture")),
        Err(e) => return slot.fail(format!("{what}: {e}")),
    };
    let mut m = opencv::core::Mat::default();
    while !stop.load(Ordering::Relaxed) {
        match cap.read(&mut m) {
            Ok(true) if !m.empty() => {
                let now = clock.now();
                if let Some(image) = gray(&m) {
                    slot.put(Frame {
                        exposure: Stamp::Local(now.saturating_sub(delay)),
                        arrival: now,
                        image,
                    });
                }
            }
            Ok(_) => return slot.fail(format!("{what}: the capture ended")),
            Err(e) => return slot.fail(format!("{what}: {e}")),
        }
    }
}

fn gray(m: &opencv::core::Mat) -> Option<GrayImage> {
    let mut g = opencv::core::Mat::default();
    if m.channels() == 1 {
        g = m.clone();
    } else {
        opencv::imgproc::cvt_color_def(m, &mut g, opencv::imgproc::COLOR_BGR2GRAY).ok()?;
    }
    let data = g.data_bytes().ok()?.to_vec();
    GrayImage::from_raw(
        u32::try_from(g.cols()).ok()?,
        u32::try_from(g.rows()).ok()?,
        data,
    )
    .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse_and_the_slot_keeps_the_newest() {
        assert_eq!(
            "stream:127.0.0.1:5600".parse(),
            Ok(Source::Stream("127.0.0.1:5600".into()))
        );
        assert_eq!("device:0".parse(), Ok(Source::Device(0)));
        assert!("device:x".parse::<Source>().is_err());
        assert!("http://x".parse::<Source>().is_err());
        let slot = Slot::default();
        let f = |t| Frame {
            exposure: Stamp::Autopilot(t),
            arrival: Duration::ZERO,
            image: GrayImage::new(1, 1),
        };
        slot.put(f(1));
        slot.put(f(2));
        assert_eq!(slot.take().map(|f| f.exposure), Some(Stamp::Autopilot(2)));
        assert!(slot.take().is_none());
        assert_eq!(slot.dropped.load(Ordering::Relaxed), 1);
    }

    /// The error of a source started with `source`, waited for up to 5 s.
    fn error_of(source: &str) -> Option<String> {
        let (slot, stop) = (Arc::new(Slot::default()), Arc::new(AtomicBool::new(false)));
        spawn(
            source.parse().ok()?,
            0.0,
            (slot.clone(), stop.clone()),
            Clock::wall(),
        );
        let t0 = Instant::now();
        let e = loop {
            if let Some(e) = slot.take_error() {
                break Some(e);
            }
            if t0.elapsed() > Duration::from_secs(5) {
                break None;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        stop.store(true, Ordering::Relaxed);
        e
    }

    #[test]
    fn a_source_that_cannot_deliver_says_why() {
        let folder = error_of("folder:/nonexistent/ofuav-frames").unwrap_or_default();
        assert!(folder.contains("/nonexistent/ofuav-frames"), "{folder}");
        let stream = error_of("stream:256.1.1.1:5600").unwrap_or_default();
        assert!(stream.contains("256.1.1.1:5600"), "{stream}");
        // A port nothing listens at: said (and retried), not a silent run without frames.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .unwrap_or(1);
        let closed = error_of(&format!("stream:127.0.0.1:{port}")).unwrap_or_default();
        assert!(closed.contains("cannot connect"), "{closed}");
        let file = error_of("file:/nonexistent/ofuav.mp4").unwrap_or_default();
        assert!(file.contains("/nonexistent/ofuav.mp4"), "{file}");
        // Taken once: the next look finds nothing new.
        let slot = Slot::default();
        slot.fail("x".into());
        assert_eq!(slot.take_error().as_deref(), Some("x"));
        assert_eq!(slot.take_error(), None);
    }
}
