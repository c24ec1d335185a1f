//! [`GrayImage`]: an 8-bit grayscale image, with bounded PNG input and atomic PNG output.

use crate::input::{read_regular, InputError};
use crate::output::{write_atomic, OutputError};
use std::fmt;
use std::path::{Path, PathBuf};

/// The largest image file read, bytes (256 MiB: a 16k x 16k gray PNG stored raw).
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 << 20;

/// The largest side of an image, px (16384: beyond any camera frame this library benches).
pub const MAX_IMAGE_SIDE_PX: u32 = 16_384;

/// The range of a pinhole focal length, px: 1 px (a 90 deg field of view over 2 px) to 1e6 px
/// (a 1 mrad field over 1000 px, beyond any lens of this field). Outside it a focal length is
/// a unit error, and in f32 (ofcore's) 1e300 px is infinite.
pub const FOCAL_LENGTH_RANGE_PX: std::ops::RangeInclusive<f64> = 1.0..=1e6;

/// Which part of a camera's image an image holds, and at what scale: a crop (a region of
/// interest) and a binning of the full frame.
///
/// Coordinates are the camera's, in pixels from its principal point (image x to the right,
/// image y down). The output pixel `(col, row)` covers camera pixels
/// `[u0 + col step, u0 + (col + 1) step) x [v0 + row step, v0 + (row + 1) step)`: its centre is at
/// `u = u0 + (col + 0.5) step`, `v = v0 + (row + 0.5) step`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Camera `u` of the left edge of the first column, px.
    pub u0: f64,
    /// Camera `v` of the top edge of the first row, px.
    pub v0: f64,
    /// Camera pixels per image pixel (1: full resolution; 2: 2 x 2 binning).
    pub step: f64,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
}

impl View {
    /// The `side x side` pixels around the principal point at full resolution (the section the
    /// flow is estimated on).
    pub fn centred(side: u32) -> Self {
        Self::whole(side, side)
    }

    /// The whole `width x height` image at full resolution, centred on the principal point.
    pub fn whole(width: u32, height: u32) -> Self {
        Self {
            u0: -f64::from(width) / 2.0,
            v0: -f64::from(height) / 2.0,
            step: 1.0,
            width,
            height,
        }
    }

    /// The camera coordinates (px from the principal point) of the image point `(x, y)` in
    /// OpenCV's convention (the centre of pixel `(col, row)` at `(col, row)`).
    pub fn to_camera(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.u0 + (x + 0.5) * self.step,
            self.v0 + (y + 0.5) * self.step,
        )
    }
}

/// An 8-bit grayscale image, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// `width * height` bytes, row after row.
    pub data: Vec<u8>,
}

/// Why an image could not be read, made or written.
#[derive(Debug)]
pub enum ImageError {
    /// The file could not be read.
    Input(InputError),
    /// The file is not a PNG (or any format the decoder knows) or is damaged.
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's words.
        reason: String,
    },
    /// A side is zero, above [`MAX_IMAGE_SIDE_PX`], or the buffer does not hold `width * height`
    /// bytes.
    BadSize {
        /// Width, px.
        width: u32,
        /// Height, px.
        height: u32,
        /// Bytes given.
        bytes: usize,
    },
    /// The file could not be written.
    Output(OutputError),
}

impl fmt::Display for ImageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(e) => e.fmt(f),
            Self::Decode { path, reason } => {
                write!(f, "{}: not a readable image: {reason}", path.display())
            }
            Self::BadSize {
                width,
                height,
                bytes,
            } => write!(
                f,
                "a {width} x {height} image with {bytes} bytes (sides 1 to {MAX_IMAGE_SIDE_PX} px, one byte a pixel)"
            ),
            Self::Output(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ImageError {}

impl GrayImage {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            data: vec![0; width as usize * height as usize],
        }
    }

    /// An image from its bytes, row after row; refused when the sizes disagree or a side is 0
    /// or above [`MAX_IMAGE_SIDE_PX`].
    pub fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Result<Self, ImageError> {
        let side_ok = |s: u32| (1..=MAX_IMAGE_SIDE_PX).contains(&s);
        if !(side_ok(width) && side_ok(height)) || data.len() != width as usize * height as usize {
            return Err(ImageError::BadSize {
                width,
                height,
                bytes: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Read a PNG (any colour type or depth; converted to 8-bit gray), a regular file of at
    /// most [`MAX_IMAGE_FILE_BYTES`] whose sides are at most [`MAX_IMAGE_SIDE_PX`]. The format is
    /// told from the bytes, so a JPEG (a camera's usual frame) is read too ([`GrayImage::load`]).
    pub fn load_png(path: &Path) -> Result<Self, ImageError> {
        Self::load(path)
    }

    /// Read a PNG or a JPEG (told from its bytes; converted to 8-bit gray) under the bounds of
    /// [`GrayImage::load_png`].
    pub fn load(path: &Path) -> Result<Self, ImageError> {
        let bytes = read_regular(path, MAX_IMAGE_FILE_BYTES).map_err(ImageError::Input)?;
        let decode = |reason: String| ImageError::Decode {
            path: path.to_owned(),
            reason,
        };
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| decode(e.to_string()))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE_PX);
        limits.max_image_height = Some(MAX_IMAGE_SIDE_PX);
        reader.limits(limits);
        let img = reader
            .decode()
            .map_err(|e| decode(e.to_string()))?
            .into_luma8();
        Self::from_raw(img.width(), img.height(), img.into_raw())
    }

    /// The image as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, ImageError> {
        let bad = || ImageError::BadSize {
            width: self.width,
            height: self.height,
            bytes: self.data.len(),
        };
        let img = image::GrayImage::from_raw(self.width, self.height, self.data.clone())
            .ok_or_else(bad)?;
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|_| bad())?;
        Ok(bytes)
    }

    /// Write as an 8-bit gray PNG, atomically ([`write_atomic`]).
    pub fn save_png(&self, path: &Path) -> Result<(), ImageError> {
        write_atomic(path, &self.to_png()?).map_err(ImageError::Output)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_png_round_trips_and_garbage_is_a_decode_error() {
        let dir = tempfile::tempdir().unwrap();
        let img = GrayImage::from_raw(3, 2, vec![0, 50, 100, 150, 200, 255]).unwrap();
        let p = dir.path().join("a.png");
        img.save_png(&p).unwrap();
        assert_eq!(GrayImage::load_png(&p).unwrap(), img);
        std::fs::write(&p, b"not a png").unwrap();
        assert!(matches!(
            GrayImage::load_png(&p),
            Err(ImageError::Decode { .. })
        ));
        assert!(matches!(
            GrayImage::from_raw(3, 2, vec![0; 5]),
            Err(ImageError::BadSize { .. })
        ));
        assert!(GrayImage::from_raw(0, 2, vec![]).is_err());
    }
}
