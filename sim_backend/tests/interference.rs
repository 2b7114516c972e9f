//! The paper's interference: a limb lying on the quilt holds it by its weight. Drags far from the limb do not
//! free it; pulling the quilt right beside the limb out from under it does.

use tuck_api::Limb;
use tuck_sim::body::Part;
use tuck_sim::cloth::ClothParams;
use tuck_sim::geometry::Shape;
use tuck_sim::manipulate::PickPlace;
use tuck_sim::scenario;
use tuck_sim::world::World;

fn drag(world: &mut World, from: [f32; 2], to: [f32; 2]) -> bool {
    let Some(particle) = world.grasp(from[0], from[1], 0.03) else {
        return false;
    };
    world.run(PickPlace {
        particle,
        release: to,
        lift_z: 0.15,
        release_z: 0.05,
        speed: 0.3,
        settle_s: 1.5,
        rest_energy: Some(2e-5),
    });
    true
}

fn segment(world: &World, part: Part) -> ([f32; 3], [f32; 3], f32) {
    match world.body.shape(part) {
        Shape::Capsule { a, b, radius } => (*a, *b, *radius),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_resting_shin_holds_the_quilt_against_a_far_drag_but_not_against_a_pull_beside_it() {
    let s = scenario::load("right_foot").unwrap();
    let mut world = World::from_scenario(&s, 4, ClothParams::default()).unwrap();
    assert_eq!(world.limbs_on_quilt(), vec![Limb::RightLeg]);
    // Far drag: the quilt's far (left) side pulled 10 cm further left.
    let far = world
        .cloth
        .pos
        .iter()
        .copied()
        .filter(|p| p[0] > 0.15 && p[1] < -0.1)
        .fold([0.0f32; 3], |a, p| if p[0] > a[0] { p } else { a });
    assert!(drag(&mut world, [far[0], far[1]], [far[0] + 0.1, far[1]]));
    assert_eq!(
        world.limbs_on_quilt(),
        vec![Limb::RightLeg],
        "a far drag does not free the foot"
    );
    // Grasp the quilt right beside the shin, on both sides, and pull it along the leg past the toes.
    let (knee, ankle, radius) = segment(&world, Part::RightShin);
    let along = [ankle[0] - knee[0], ankle[1] - knee[1]];
    let len = (along[0].powi(2) + along[1].powi(2)).sqrt();
    let (dir, side) = (
        [along[0] / len, along[1] / len],
        [-along[1] / len, along[0] / len],
    );
    for _round in 0..2 {
        if world.limbs_on_quilt().is_empty() {
            break;
        }
        for sign in [-1.0f32, 1.0] {
            let spot = [
                (knee[0] + ankle[0]) / 2.0 + sign * side[0] * (radius + 0.02),
                (knee[1] + ankle[1]) / 2.0 + sign * side[1] * (radius + 0.02),
            ];
            let from = nearest_quilt_point(&world, spot);
            assert!(drag(
                &mut world,
                from,
                [from[0] + dir[0] * 0.3, from[1] + dir[1] * 0.3]
            ));
        }
    }
    assert!(
        world.limbs_on_quilt().is_empty(),
        "pulled out from under the foot; still on: {:?}",
        world.limbs_on_quilt()
    );
}

fn nearest_quilt_point(world: &World, spot: [f32; 2]) -> [f32; 2] {
    let p = world.cloth.pos[world.nearest_particle(spot[0], spot[1]).unwrap()];
    [p[0], p[1]]
}

#[test]
fn dragging_both_sides_of_a_forearm_downward_frees_it() {
    let s = scenario::load("left_arm").unwrap();
    let mut world = World::from_scenario(&s, 6, ClothParams::default()).unwrap();
    assert_eq!(world.limbs_on_quilt(), vec![Limb::LeftArm]);
    // A far drag first: the quilt's right-hand foot corner pulled 10 cm outward.
    let far = world
        .cloth
        .pos
        .iter()
        .copied()
        .fold([0.0f32, 1.0, 0.0], |a, p| {
            if p[1] - p[0] < a[1] - a[0] {
                p
            } else {
                a
            }
        });
    assert!(drag(
        &mut world,
        [far[0], far[1]],
        [far[0] - 0.1, far[1] - 0.05]
    ));
    assert_eq!(
        world.limbs_on_quilt(),
        vec![Limb::LeftArm],
        "a far drag does not free the arm"
    );
    let (elbow, wrist, radius) = segment(&world, Part::LeftForearm);
    let hand = segment(&world, Part::LeftHand);
    let lowest = elbow[1].min(wrist[1]).min(hand.1[1]) - hand.2;
    // Where the arm lies on the quilt: the resting part nearest the quilt's top edge decides the grasps.
    let on: Vec<[f32; 3]> = [Part::LeftForearm, Part::LeftHand]
        .iter()
        .map(|&p| segment(&world, p))
        .filter(|(a, _, _)| a[2] > 0.04)
        .map(|(a, b, _)| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, a[2]])
        .collect();
    let center = on.first().copied().unwrap_or([wrist[0], wrist[1], 0.0]);
    for side in [-1.0f32, 1.0] {
        let target = [center[0] + side * (radius + 0.025), center[1]];
        // The quilt point nearest that spot, beside the arm.
        let nearest = nearest_quilt_point(&world, target);
        assert!(drag(
            &mut world,
            [nearest[0], nearest[1]],
            [nearest[0], lowest - 0.15]
        ));
    }
    assert!(
        world.limbs_on_quilt().is_empty(),
        "still on: {:?}",
        world.limbs_on_quilt()
    );
}

#[test]
fn a_freed_forearm_comes_down_to_the_mattress() {
    let s = scenario::load("left_arm").unwrap();
    let mut world = World::from_scenario(&s, 6, ClothParams::default()).unwrap();
    let on_mattress = tuck_sim::body::Body::new(6)
        .shape(Part::LeftForearm)
        .bottom_z();
    let raised = world.body.shape(Part::LeftForearm).bottom_z();
    assert!(
        raised > on_mattress + 0.002,
        "the scenario lays the forearm on the quilt: {raised} against {on_mattress}"
    );
    // Pull the whole quilt away toward the feet, far from the arm: nothing is left under it.
    let (_, wrist, _) = segment(&world, Part::LeftForearm);
    for _ in 0..2 {
        let from = nearest_quilt_point(&world, [wrist[0] + 0.05, wrist[1]]);
        assert!(drag(&mut world, from, [from[0], -0.44]));
    }
    assert!(
        world.limbs_on_quilt().is_empty(),
        "{:?}",
        world.limbs_on_quilt()
    );
    let now = world.body.shape(Part::LeftForearm).bottom_z();
    assert!(
        (now - on_mattress).abs() < 1e-4,
        "freed, the forearm lies on the mattress again: {now} against {on_mattress}"
    );
}
