//! # ofio: images, input and output for ofuav
//!
//! The small `std` layer every crate above `ofcore` shares, with nothing of the simulator or
//! the estimators in it:
//!
//! * [`GrayImage`]: an 8-bit grayscale image, with PNG read and write;
//! * [`input`]: files read only when they are regular files, within a stated size
//!   ([`input::read_regular`]): a FIFO, a device or `/dev/zero` is a clear error, never a hang
//!   or an exhausted memory;
//! * [`toml_input`]: TOML read into a type, an error naming the key and the line;
//! * [`output`]: outputs that are whole or absent. A file is written to a temporary file in
//!   its folder, synced and renamed into place ([`output::write_atomic`]); a folder is built
//!   beside its target and moved into place whole ([`output::StagedDir`]), under a lock that
//!   refuses a second writer; nothing that is not a regular file (or a folder, for a folder)
//!   is ever replaced;
//! * [`lens`]: a real camera's intrinsics and distortion (OpenCV's radial-tangential and
//!   fisheye models), shared by the renderer, the estimators and recorded frames;
//! * [`version`]: the version and commit every output is stamped with.

#![cfg_attr(test, allow(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod image;
pub mod input;
pub mod lens;
pub mod output;
pub mod toml_input;
pub mod version;

pub use image::{GrayImage, ImageError, View};
pub use lens::{Distortion, Lens, LensError};
