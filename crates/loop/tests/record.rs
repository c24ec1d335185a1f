//! `ofvision record` on scenarios that measure from frames: the recording follows the flight
//! `ofvision fly` flies, and its frames show what that flight saw (the landing pad).

#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use ofloop::record::{record, write_sequence, Recording};
use ofsim::render::PadKind;
use ofsim::scenario::Scenario;
use ofvision::recorded::Sequence;
use std::path::PathBuf;

fn scenario(name: &str) -> Scenario {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/scenarios");
    let mut sc = Scenario::load(&dir.join(name), &[]).unwrap();
    sc.sim.t_max_s = 1.0;
    sc
}

/// A vision scenario was refused by the simulator alone and recorded "0 frames"; now it is
/// flown with vision in the loop, and every recorded pose is the vision flight's.
#[test]
fn a_vision_scenario_records_the_poses_of_its_vision_flight() {
    let sc = scenario("vision_all_tracking.toml");
    let out = tempfile::tempdir().unwrap();
    let rec = Recording {
        start_s: 0.0,
        frames: 20,
        pixel_noise: 2.0,
    };
    record(&sc, &rec, out.path()).unwrap();
    let seq = Sequence::open(out.path()).unwrap();
    assert_eq!(seq.rows.len(), 20);

    let mut flown = sc.clone();
    flown.sim.log_every_s = 1.0 / sc.camera.rate_hz;
    flown.sim.stop_when_target_leaves_view = false;
    let mut rows = Vec::new();
    ofloop::in_loop::fly(&flown, None, Some(&mut rows), None).unwrap();
    for r in &seq.rows {
        let log = rows
            .iter()
            .find(|l| (l.t_s - r.t_s).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no flight row at {} s", r.t_s));
        let pos = [r.x_ned_m.unwrap(), r.y_ned_m.unwrap(), r.z_ned_m.unwrap()];
        for (a, b) in pos.iter().zip(log.pos_ned_m.iter()) {
            assert!(
                (a - b).abs() < 1e-9,
                "{} s: {pos:?} against {}",
                r.t_s,
                log.pos_ned_m
            );
        }
    }
}

/// The same poses rendered with and without the scenario's pad: the pad's black and white
/// cells are in the frames (it used to be left out of every recording).
#[test]
fn recorded_frames_show_the_scenarios_landing_pad() {
    let mut sc = scenario("vision_all_tracking.toml");
    // Straight above the pad at 6 m: the 4 m marker fills half the section.
    sc.initial.position_ned_m = [0.0, 0.0, -6.0];
    sc.flow = ofsim::sensors::FlowSensorMode::Ideal;
    sc.sensing.target = ofsim::sensors::Source::Truth;
    sc.sensing.obstacles = ofsim::sensors::Source::Truth;
    sc.target.pad = Some(PadKind::NestedAruco);
    let rec = Recording {
        start_s: 0.0,
        frames: 2,
        pixel_noise: 0.0,
    };
    let (with, without) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    record(&sc, &rec, with.path()).unwrap();
    let mut with_seq = Sequence::open(with.path()).unwrap();
    let frames = with_seq.rows.iter().map(|r| {
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            r.qw.unwrap(),
            r.qx.unwrap(),
            r.qy.unwrap(),
            r.qz.unwrap(),
        ));
        let pos =
            nalgebra::Vector3::new(r.x_ned_m.unwrap(), r.y_ned_m.unwrap(), r.z_ned_m.unwrap());
        (*r, q, pos)
    });
    let frames: Vec<_> = frames.collect();
    let mut bare = sc.clone();
    bare.target.pad = Some(PadKind::None);
    write_sequence(&bare, 0.0, frames, without.path()).unwrap();
    let a = with_seq.section(0).unwrap();
    let b = Sequence::open(without.path()).unwrap().section(0).unwrap();
    // Noise-free frames of the same pose: only the pad tells them apart, its black and white
    // cells far from the ground's gray levels over a good part of the view.
    let n = a.data.len();
    let apart = a
        .data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| x.abs_diff(**y) > 100)
        .count();
    assert!(
        apart * 5 > n,
        "{apart} of {n} pixels over 100 gray levels apart"
    );
}
