//! The landing pad under the outdoor corruptions of `ofvision::outdoor`: rendered whole frames
//! from 20 m to 0.4 m, each corruption applied, the detection's error against the truth.
//!
//! `cargo run --release -p ofvision --example pad_outdoor`

use nalgebra::UnitQuaternion;
use ofsim::camera::CameraParams;
use ofsim::render::{LandingPad, PadKind, RenderMode, Renderer, Texture, View};
use ofsim::vehicle::V3;
use ofvision::corrupt::{Case, Class};
use ofvision::outdoor::{outdoor, Outdoor};
use ofvision::target::{PadDetector, PadSpec};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    ofvision::set_opencv_threads(1)?;
    let cam = CameraParams::default();
    let det = PadDetector::new(PadSpec::nested_aruco())?;
    let view = View {
        u0: -450.0,
        v0: -450.0,
        step: 1.0,
        width: 900,
        height: 900,
    };
    let mut r = ChaCha8Rng::seed_from_u64(9);
    let poses: Vec<(V3, UnitQuaternion<f64>)> = [20.0, 10.0, 5.0, 2.0, 1.0, 0.4]
        .iter()
        .enumerate()
        .map(|(k, &h)| {
            let q = UnitQuaternion::from_euler_angles(0.04, -0.03, 0.5 * k as f64);
            (V3::new(0.1 * h, -0.08 * h, -h), q)
        })
        .collect();
    println!("| corruption | found | worst error px | worst confidence over 2 px |");
    println!("|---|---|---|---|");
    let mut kinds: Vec<Option<Outdoor>> = vec![None];
    kinds.extend(Outdoor::ALL.iter().copied().map(Some));
    for kind in kinds {
        let (mut found, mut worst, mut bad_conf) = (0, 0.0f64, None::<f64>);
        for (pos, q) in &poses {
            let pad = LandingPad::new(PadKind::NestedAruco, V3::zeros());
            let mut rd = Renderer::new(cam, Texture::procedural(3), vec![], 2.0, 3)
                .with_mode(RenderMode::Atlas)
                .with_pad(pad);
            let img = rd.render_view(q, pos, &view)?;
            let img = match kind {
                None => img,
                Some(k) => {
                    let c = Case {
                        class: Class::Shift,
                        level: 0.0,
                        prev: img.clone(),
                        curr: img,
                        truth: None,
                    };
                    outdoor(&c, k, &mut r)?.curr
                }
            };
            let f = cam.f_px;
            let p = q.inverse_transform_vector(&(-pos));
            let t = (f * p.x / p.z, f * p.y / p.z);
            if let Ok(d) = det.detect(&img, &view) {
                found += 1;
                let e = ((d.pixel.0 - t.0).powi(2) + (d.pixel.1 - t.1).powi(2)).sqrt();
                worst = worst.max(e);
                if e > 2.0 {
                    bad_conf = Some(bad_conf.map_or(d.confidence, |b: f64| b.max(d.confidence)));
                }
            }
        }
        println!(
            "| {} | {found}/{} | {worst:.2} | {} |",
            kind.map_or("clean".to_owned(), |k| k.name()),
            poses.len(),
            bad_conf.map_or("-".to_owned(), |c| format!("{c:.2}"))
        );
    }
    Ok(())
}
