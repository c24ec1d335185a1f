//! Criterion benchmarks of the core: a controller update (tracking with avoidance of 1, 8 and
//! the full capacity of obstacles, and of 1 without the flow-bias observer), on a flow that
//! changes every step as a real one does, and the spherical flow from 10, 100 and 1000 points.
//!
//! `cargo bench -p ofcore --bench controller`
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ofcore::controller::{Controller, ControllerParams, FlowSample, Measurements, Mode};
use ofcore::flow_bias_observer::FlowBiasObserverParams;
use ofcore::obstacle_avoidance::{ObstacleMeasurement, ObstacleParams, DEFAULT_OBSTACLE_CAPACITY};
use ofcore::spherical_flow::{point_set_moments, translational_flow};
use ofcore::{Attitude, Mat3, Vec3};
use std::hint::black_box;

const CAP: usize = DEFAULT_OBSTACLE_CAPACITY;

fn controller_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller_update");
    for (label, n_obstacles, observer) in [
        ("tracking_with_avoidance", 1usize, true),
        ("tracking_with_avoidance", 8, true),
        ("tracking_with_avoidance", CAP, true),
        ("tracking_with_avoidance_no_bias_observer", 1, false),
    ] {
        let mut params = ControllerParams::<CAP>::paper();
        if !observer {
            params.flow_bias = FlowBiasObserverParams::DISABLED;
        }
        for o in params.obstacles.iter_mut().take(n_obstacles) {
            *o = ObstacleParams {
                enabled: true,
                alpha: 0.05,
                k_o_m_s2: 21.0,
            };
        }
        let mut ctrl = Controller::new(params).unwrap();
        let mut meas = Measurements::<CAP>::none();
        meas.attitude = Some(Attitude::from_euler_rad(0.05, -0.03, 0.2).unwrap());
        meas.omega_body_rad_s = Some(Vec3::new(0.01, -0.02, 0.005));
        meas.flow = FlowSample::Ned {
            w_ned_1_s: Vec3::new(-0.05, -0.05, 0.04),
            quality: 255,
        };
        meas.target_bearing_body = Some(Vec3::new(-1.0, -1.0, 1.0));
        for (i, o) in meas.obstacles.iter_mut().take(n_obstacles).enumerate() {
            *o = Some(ObstacleMeasurement {
                bearing_body: Vec3::new(-1.0 + 0.01 * i as f32, -1.0, 0.8),
                w_ned_1_s: Vec3::new(-0.1, -0.1, 0.1),
            });
        }
        group.bench_with_input(
            BenchmarkId::new(label, n_obstacles),
            &n_obstacles,
            |b, _| {
                // The flow changes a little every step, as a real one does (a flow repeated bit
                // for bit is refused as a stuck sensor, and the update takes the fallback path).
                let mut k = 0u32;
                b.iter(|| {
                    k = k.wrapping_add(1);
                    let jitter = (k & 63) as f32 * 1e-5;
                    meas.flow = FlowSample::Ned {
                        w_ned_1_s: Vec3::new(-0.05 + jitter, -0.05, 0.04),
                        quality: 255,
                    };
                    black_box(ctrl.update(
                        black_box(&meas),
                        Mode::TrackingWithAvoidance,
                        black_box(0.01),
                    ))
                })
            },
        );
    }
    group.finish();
}

fn spherical_flow(c: &mut Criterion) {
    let mut group = c.benchmark_group("spherical_flow");
    for n in [10usize, 100, 1000] {
        let pts: Vec<Vec3> = (0..n)
            .map(|i| {
                let a = i as f32 * 2.399_963; // golden angle spiral over a 60 deg cone
                let r = 0.5 * ((i as f32 + 0.5) / n as f32).sqrt();
                Vec3::new(r * a.cos(), r * a.sin(), 1.0)
            })
            .collect();
        let eta = Vec3::new(0.05, -0.02, 1.0).normalize();
        let q_dot = Vec3::new(0.01, 0.02, -0.01);
        let omega = Vec3::new(0.01, 0.02, 0.03);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let m = point_set_moments(black_box(&pts), &eta).unwrap();
                black_box(translational_flow(
                    &m.q_body,
                    &q_dot,
                    &m.q_matrix_body,
                    &omega,
                    &Mat3::identity(),
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, controller_update, spherical_flow);
criterion_main!(benches);
