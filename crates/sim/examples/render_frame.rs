//! Render one section of the camera's view and write it as PNG.
//!
//! `cargo run --release -p ofsim --example render_frame -- OUT.png [HEIGHT_M]`

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{Renderer, Sphere, Texture};
use ofsim::vehicle::V3;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| "frame.png".into());
    let h: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let cam = CameraParams::default();
    let sphere = Sphere {
        center_ned_m: V3::new(1.0, 0.5, -h + 3.0),
        radius_m: 0.3,
    };
    let tex = Texture::procedural(1);
    for (sph, noise) in [(vec![], 0.0), (vec![sphere], 0.0), (vec![sphere], 2.0)] {
        let mut r = Renderer::new(cam, tex.clone(), sph, noise, 1);
        let t = std::time::Instant::now();
        for _ in 0..20 {
            std::hint::black_box(r.render(
                &UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3),
                &V3::new(0.0, 0.0, -h),
            ));
        }
        eprintln!("noise {noise}: {:?} per frame", t.elapsed() / 20);
    }
    let mut r = Renderer::new(cam, tex, vec![sphere], 2.0, 1);
    let t = std::time::Instant::now();
    let img = r.render(
        &UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3),
        &V3::new(0.0, 0.0, -h),
    );
    eprintln!("rendered {}x{} in {:?}", img.width, img.height, t.elapsed());
    img.save_png(std::path::Path::new(&out))
        .map_err(|e| e.to_string())
}
