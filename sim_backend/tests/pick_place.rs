//! `tuck sim pick-place`'s experiment and the motion under it: what the arm refuses, that every motion ends,
//! and the corner-to-centre fold.

use tuck_sim::cloth::{Cloth, ClothParams, StepParams};
use tuck_sim::manipulate::{Motion, PickPlace};
use tuck_sim::pick_place::{run, Experiment};

fn experiment(release: (f32, f32)) -> Experiment {
    Experiment {
        cloth: ClothParams {
            n: 32,
            self_collision: true,
            ..ClothParams::default()
        },
        grasp: (0, 0),
        release,
        lift_m: 0.15,
        speed_mps: 0.3,
        settle_s: 1.5,
    }
}

#[test]
fn bad_requests_are_refused_naming_the_flag() {
    let cases = [
        (
            Experiment {
                release: (f32::NAN, f32::NAN),
                ..experiment((0.0, 0.0))
            },
            "--release ",
        ),
        (
            Experiment {
                release: (f32::INFINITY, 0.0),
                ..experiment((0.0, 0.0))
            },
            "--release ",
        ),
        (experiment((1000.0, 1000.0)), "--release "),
        (
            Experiment {
                speed_mps: 1e-9,
                ..experiment((0.0, 0.0))
            },
            "--speed ",
        ),
        (
            Experiment {
                lift_m: 1e9,
                ..experiment((0.0, 0.0))
            },
            "--lift ",
        ),
        (
            Experiment {
                settle_s: 1e9,
                ..experiment((0.0, 0.0))
            },
            "--settle ",
        ),
        (
            Experiment {
                grasp: (32, 0),
                ..experiment((0.0, 0.0))
            },
            "--grasp ",
        ),
    ];
    for (e, flag) in cases {
        match run(&e) {
            Err(why) => assert!(why.starts_with(flag), "{why}"),
            Ok(_) => panic!("{e:?} ran"),
        }
    }
}

/// A motion that slipped past the check (here built by hand) still ends, cut short by its time limit.
#[test]
fn every_motion_ends_within_its_time_limit() {
    let params = ClothParams {
        n: 6,
        size_m: 0.2,
        ..ClothParams::default()
    };
    let step = StepParams::default();
    let plan = PickPlace {
        particle: 0,
        release: [0.1, 0.1],
        lift_z: 0.1,
        release_z: 0.03,
        speed: 0.3,
        settle_s: 0.5,
        rest_energy: None,
    };
    for bad in [
        PickPlace {
            release: [f32::NAN, f32::NAN],
            ..plan.clone()
        },
        PickPlace {
            speed: 1e-9,
            ..plan.clone()
        },
        PickPlace {
            speed: f32::NAN,
            ..plan.clone()
        },
        PickPlace {
            settle_s: f32::INFINITY,
            ..plan.clone()
        },
    ] {
        let mut cloth = Cloth::flat(params.clone(), [0.0, 0.0, 0.005]).unwrap();
        let motion = Motion::start(&mut cloth, bad.clone());
        let limit = motion.limit_s();
        assert!(limit <= tuck_sim::arm::MAX_MOTION_S, "{limit}");
        let why = motion.run(&mut cloth, &step, &[]).unwrap_err();
        assert!(why.contains("did not finish"), "{why}");
        // (f32 sums of the substep drift by a few substeps over two minutes.)
        assert!(
            cloth.time <= f64::from(limit) * 1.01,
            "{bad:?}: {}",
            cloth.time
        );
        assert!(cloth.inv_mass[0] > 0.0, "the gripper let go");
    }
    // A sound motion is not cut short.
    let mut cloth = Cloth::flat(params, [0.0, 0.0, 0.005]).unwrap();
    Motion::start(&mut cloth, plan)
        .run(&mut cloth, &step, &[])
        .unwrap();
}

/// The corner carried to the middle of the quilt stays there, whichever side of a triangle edge or grid line
/// the release lands on. A release at exactly (0, 0) used to unfold: friction between the layers acted only
/// on a vertex above a triangle, never on a layer sliding over a vertex pinned on the mattress, so the crease
/// (which shortens as the fold opens) pulled the flap back where the grid happened to let it.
#[test]
fn a_corner_folded_to_the_centre_stays_folded() {
    let thickness = ClothParams::default().thickness_m;
    let fold = |release: (f32, f32)| {
        let out = run(&experiment(release)).unwrap();
        let corner = out.final_positions[0];
        let off = ((corner[0] - release.0).powi(2) + (corner[1] - release.1).powi(2)).sqrt();
        assert!(
            off < 0.05 && (corner[2] - 2.0 * thickness).abs() < 0.5 * thickness,
            "release at {release:?}: the corner ended at {corner:?}"
        );
        // The flap: the particles lying on the lower layer.
        out.final_positions
            .iter()
            .filter(|p| p[2] > 1.5 * thickness)
            .count()
    };
    let centre = fold((0.0, 0.0));
    let beside = fold((0.01, 0.01));
    assert!(
        centre > 80 && (centre as f32 / beside as f32 - 1.0).abs() < 0.25,
        "the flap at (0, 0) ({centre} particles) is the flap at (0.01, 0.01) ({beside})"
    );
    for release in [(-0.01, -0.01), (0.01, 0.0), (0.0, -0.01)] {
        fold(release);
    }
}
