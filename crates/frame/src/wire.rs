//! The frame stream: camera frames over a byte stream (TCP on loopback from `ofsitl` to `ofrt`,
//! or any pipe), one message a frame, little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 4 | magic `OFFR` |
//! | 1 | version, 1 |
//! | 3 | zero |
//! | 8 | exposure time, µs, on the autopilot's clock (its time since boot) |
//! | 4 | width, px |
//! | 4 | height, px |
//! | width x height | 8-bit gray pixels, row after row |
//!
//! A reader refuses a wrong magic or version and a side of 0 or above
//! [`ofio::image::MAX_IMAGE_SIDE_PX`] before it allocates anything: a stream that is not one ends
//! with an error, never a huge allocation.

use ofio::GrayImage;
use std::fmt;
use std::io::{self, Read, Write};

/// The magic word.
pub const MAGIC: [u8; 4] = *b"OFFR";
/// The format's version.
pub const VERSION: u8 = 1;
/// Header bytes.
pub const HEADER_BYTES: usize = 24;

/// A frame on the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireFrame {
    /// Exposure, µs on the autopilot's clock.
    pub exposure_us: u64,
    /// The image.
    pub image: GrayImage,
}

/// Why a stream is not a frame stream.
#[derive(Debug)]
pub enum WireError {
    /// The stream failed or ended.
    Io(io::Error),
    /// Not this format: the magic or the version.
    NotAFrameStream,
    /// A side of 0 or too large.
    BadSize(u32, u32),
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(e) => write!(f, "frame stream: {e}"),
            Self::NotAFrameStream => f.write_str("frame stream: not an OFFR version 1 stream"),
            Self::BadSize(w, h) => write!(f, "frame stream: a {w} x {h} frame"),
        }
    }
}

impl std::error::Error for WireError {}

impl From<io::Error> for WireError {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

/// Write one frame.
pub fn write_frame(w: &mut impl Write, frame: &WireFrame) -> io::Result<()> {
    let mut h = [0u8; HEADER_BYTES];
    h[..4].copy_from_slice(&MAGIC);
    h[4] = VERSION;
    h[8..16].copy_from_slice(&frame.exposure_us.to_le_bytes());
    h[16..20].copy_from_slice(&frame.image.width.to_le_bytes());
    h[20..24].copy_from_slice(&frame.image.height.to_le_bytes());
    w.write_all(&h)?;
    w.write_all(&frame.image.data)?;
    w.flush()
}

/// Read one frame.
pub fn read_frame(r: &mut impl Read) -> Result<WireFrame, WireError> {
    let mut h = [0u8; HEADER_BYTES];
    r.read_exact(&mut h)?;
    let word = |a: usize| u32::from_le_bytes([h[a], h[a + 1], h[a + 2], h[a + 3]]);
    if h[..4] != MAGIC || h[4] != VERSION {
        return Err(WireError::NotAFrameStream);
    }
    let mut t = [0u8; 8];
    t.copy_from_slice(&h[8..16]);
    let (width, height) = (word(16), word(20));
    let side_ok = |s: u32| (1..=ofio::image::MAX_IMAGE_SIDE_PX).contains(&s);
    if !(side_ok(width) && side_ok(height)) {
        return Err(WireError::BadSize(width, height));
    }
    let mut data = vec![0u8; width as usize * height as usize];
    r.read_exact(&mut data)?;
    let image =
        GrayImage::from_raw(width, height, data).map_err(|_| WireError::BadSize(width, height))?;
    Ok(WireFrame {
        exposure_us: u64::from_le_bytes(t),
        image,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_round_trips_and_garbage_is_refused() {
        let image = GrayImage::from_raw(3, 2, vec![1, 2, 3, 4, 5, 6])
            .unwrap_or_else(|_| GrayImage::new(1, 1));
        let f = WireFrame {
            exposure_us: 123_456_789,
            image,
        };
        let mut buf = Vec::new();
        write_frame(&mut buf, &f).unwrap_or(());
        assert_eq!(buf.len(), HEADER_BYTES + 6);
        assert_eq!(read_frame(&mut buf.as_slice()).ok(), Some(f));
        let mut bad = buf.clone();
        bad[0] = b'X';
        assert!(matches!(
            read_frame(&mut bad.as_slice()),
            Err(WireError::NotAFrameStream)
        ));
        let mut huge = buf.clone();
        huge[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            read_frame(&mut huge.as_slice()),
            Err(WireError::BadSize(..))
        ));
        // Truncated: an I/O error, not a short frame
        assert!(matches!(
            read_frame(&mut &buf[..HEADER_BYTES + 2]),
            Err(WireError::Io(_))
        ));
    }
}
