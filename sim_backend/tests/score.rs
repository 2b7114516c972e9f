//! The paper's score: 100 when only the head is exposed, 0 whenever the face is covered; keypoints project
//! onto the infant and hide under the quilt.

use tuck_sim::body::Part;
use tuck_sim::cloth::ClothParams;
use tuck_sim::scenario::{QuiltPlacement, Scenario};
use tuck_sim::world::World;

fn placed(center_y: f32) -> World {
    let s = Scenario {
        name: "test".into(),
        description: String::new(),
        quilt: QuiltPlacement {
            center: (0.0, center_y),
            rotation_deg: 0.0,
            jitter_m: 0.0,
            jitter_deg: 0.0,
            kicks: 0,
        },
        on_quilt: Vec::new(),
    };
    World::from_scenario(
        &s,
        2,
        ClothParams {
            size_m: 0.8,
            ..ClothParams::default()
        },
    )
    .unwrap()
}

#[test]
fn a_quilt_spread_from_the_neck_down_scores_100_and_one_over_the_face_scores_0() {
    // Top edge just below the chin (the head's lowest point is near y = 0.2).
    let covered = placed(0.19 - 0.4).coverage();
    assert!(!covered.face_covered);
    assert!(
        covered.score >= 99.0,
        "score {} with coverage {:?}",
        covered.score,
        covered.parts
    );
    assert!(covered.parts[&Part::Head] < 0.5, "the head stays out");

    let over_face = placed(0.1).coverage();
    assert!(over_face.face_covered);
    assert_eq!(over_face.score, 0.0);

    let kicked_off = placed(-0.45).coverage();
    assert!(!kicked_off.face_covered);
    assert!(
        kicked_off.score < 60.0 && kicked_off.score > 0.0,
        "legs only: {}",
        kicked_off.score
    );
    assert!(
        kicked_off.parts[&Part::Torso] < 0.5 && kicked_off.parts[&Part::LeftShin] > 0.9,
        "{:?}",
        kicked_off.parts
    );
}

#[test]
fn keypoints_land_on_the_infant_and_hide_under_the_quilt() {
    let mut world = placed(0.19 - 0.4);
    let frame = world.render();
    let kp = tuck_sim::truth::keypoints(&world.body, &world.camera, &frame);
    assert_eq!(kp.points.len(), tuck_api::WHOLEBODY_KEYPOINTS);
    let nose = kp.points[0];
    assert_eq!(nose.score, 1.0, "the face is visible");
    let at = |x: f32, y: f32| frame.instance[y as usize * frame.width as usize + x as usize];
    assert_eq!(at(nose.x, nose.y), Part::Head.instance());
    // Knees and ankles are under the quilt.
    for k in [13, 14, 15, 16] {
        assert!(
            kp.points[k].score < 0.5,
            "keypoint {k} should be hidden: {:?}",
            kp.points[k]
        );
    }
    assert!(
        kp.points[23..].iter().all(|p| p.score == 0.0),
        "indices the body does not define"
    );
}
