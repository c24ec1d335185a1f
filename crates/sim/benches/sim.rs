//! Simulator speed: RK4 steps per second of the rigid body on one core, the real-time factor of
//! the noisy-flow tracking scenario (one core), and the runs per second of a 10 000-start
//! field-of-view sweep on all cores; the frame renderer's time per 200 x 200 section and per
//! whole 900 x 900 image over a descent (on all cores; `RAYON_NUM_THREADS=1` for one).
//!
//! `cargo bench -p ofsim --bench sim`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use ofsim::scenario::Scenario;
use ofsim::sweep::{run_sweep, Shard};
use ofsim::vehicle::{ActuatorCommand, RigidBody, VehicleState, V3};
use std::hint::black_box;
use std::path::PathBuf;

fn scenario(name: &str) -> Scenario {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../data/scenarios/{name}.toml"));
    Scenario::load(&p, &[]).expect("scenario")
}

fn rk4(c: &mut Criterion) {
    let params = ofsim::vehicle::VehicleParams::default();
    let body = RigidBody::new(params, 9.80665);
    let mut s = VehicleState::hovering(V3::new(0.0, 0.0, -20.0), &params, 9.80665);
    s.omega_body_rad_s = V3::new(0.1, -0.2, 0.05);
    let cmd = ActuatorCommand {
        thrust_n: 930.0,
        torque_body_nm: V3::new(1.0, -2.0, 0.5),
    };
    let mut g = c.benchmark_group("rk4");
    g.throughput(Throughput::Elements(1000));
    g.bench_function("1000_steps_1khz", |b| {
        b.iter(|| {
            let mut x = s;
            for _ in 0..1000 {
                x = body.step(&x, &cmd, &V3::zeros(), 0.001);
            }
            black_box(x)
        })
    });
    g.finish();
}

fn scenario_run(c: &mut Criterion) {
    let sc = scenario("noisy_tracking");
    let flight_s = ofsim::sim::run(&sc, None).flight_time_s;
    let mut g = c.benchmark_group("noisy_tracking");
    g.sample_size(20);
    g.bench_function(format!("whole_run_{flight_s:.1}_s_of_flight"), |b| {
        b.iter(|| black_box(ofsim::sim::run(&sc, None)))
    });
    g.finish();
}

fn sweep(c: &mut Criterion) {
    let sc = scenario("fov_domain");
    let mut spec = sc.sweep.expect("sweep");
    spec.x_m.count = 100;
    spec.y_m.count = 100;
    let mut g = c.benchmark_group("fov_sweep");
    g.sample_size(10);
    g.throughput(Throughput::Elements(spec.len() as u64));
    g.bench_function("10000_starts_all_cores", |b| {
        b.iter(|| black_box(run_sweep(&sc, &spec, Shard::ALL, &|| ())))
    });
    g.finish();
}

fn render(c: &mut Criterion) {
    use nalgebra::UnitQuaternion;
    use ofsim::render::{RenderMode, Renderer, Sphere, Texture};
    let cam = ofsim::camera::CameraParams::default();
    let tex = Texture::procedural(1);
    let q = UnitQuaternion::from_euler_angles(0.05, -0.1, 0.3);
    let pos = V3::new(0.0, 0.0, -20.0);
    let sphere = Sphere {
        center_ned_m: V3::new(1.0, 0.5, -17.0),
        radius_m: 0.3,
    };
    // A descent from 20 m to 0.5 m in 500 frames (4 cm a frame sideways): each iteration the
    // next pose, so that the atlas renders the tiles a flight needs, not one cached frame.
    let descent: Vec<V3> = (0..500)
        .map(|k| {
            let s = f64::from(k) / 500.0;
            V3::new(8.0 * s, 12.0 * s, -20.0 * (0.025f64).powf(s))
        })
        .collect();
    let mut g = c.benchmark_group("render_200x200");
    for mode in [RenderMode::Exact, RenderMode::Atlas] {
        let tag = format!("{mode:?}").to_lowercase();
        for (name, spheres, noise) in [
            ("ground", vec![], 0.0),
            ("ground_noise_2", vec![], 2.0),
            ("ground_sphere_noise_2", vec![sphere], 2.0),
        ] {
            let mut r = Renderer::new(cam, tex.clone(), spheres, noise, 1).with_mode(mode);
            g.bench_function(format!("{tag}/{name}"), |b| {
                b.iter(|| black_box(r.render(&q, &pos)))
            });
        }
        let mut r = Renderer::new(cam, tex.clone(), vec![], 2.0, 1).with_mode(mode);
        let mut k = 0;
        g.bench_function(format!("{tag}/descent_noise_2"), |b| {
            b.iter(|| {
                k = (k + 1) % descent.len();
                black_box(r.render(&q, &descent[k]))
            })
        });
    }
    g.finish();
    // The whole 900 x 900 image over the same descent: the frame ofsitl streams each 40 ms of
    // real time, rendered in its simulation thread.
    let mut g = c.benchmark_group("render_900x900");
    g.sample_size(20);
    let mut r = Renderer::new(cam, tex.clone(), vec![], 2.0, 1).with_mode(RenderMode::Atlas);
    let whole = ofsim::render::View::whole(cam.width_px, cam.height_px);
    let mut k = 0;
    g.bench_function("atlas/descent_noise_2", |b| {
        b.iter(|| {
            k = (k + 1) % descent.len();
            black_box(r.render_view(&q, &descent[k], &whole))
        })
    });
    g.finish();
}

criterion_group!(benches, rk4, scenario_run, sweep, render);
criterion_main!(benches);
