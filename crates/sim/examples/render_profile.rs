//! Render a descent of sections with a render path, for profiling; prints the time a frame and
//! a hash of every frame's pixels, so that a change of the renderer that must not change a
//! frame is checked by the hash (the same before and after, with one toolchain).
//!
//! `cargo run --release -p ofsim --example render_profile -- [atlas|exact] [FRAMES] [NOISE]`

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{RenderMode, Renderer, Texture};
use ofsim::vehicle::V3;
use std::hash::{Hash, Hasher};

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = match args.next().as_deref() {
        Some("exact") => RenderMode::Exact,
        _ => RenderMode::Atlas,
    };
    let n: u32 = args.next().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let noise: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let mut r = Renderer::new(
        CameraParams::default(),
        Texture::procedural(1),
        vec![],
        noise,
        1,
    )
    .with_mode(mode);
    let q = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3);
    let t = std::time::Instant::now();
    let mut hash = std::collections::hash_map::DefaultHasher::new();
    for k in 0..n {
        let s = f64::from(k) / f64::from(n);
        let pos = V3::new(8.0 * s, 12.0 * s, -20.0 * 0.025f64.powf(s));
        std::hint::black_box(r.render(&q, &pos))
            .data
            .hash(&mut hash);
    }
    eprintln!(
        "{mode:?}: {:?} a frame, {} tiles, frames' hash {:016x}",
        t.elapsed() / n,
        r.atlas().tiles_rendered,
        hash.finish()
    );
}
