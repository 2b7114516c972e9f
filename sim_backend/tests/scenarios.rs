//! Scenario episodes start as described: the named limbs lie on the quilt (and only those), the face is clear,
//! ground truth is consistent with the picture.

use tuck_api::Limb;
use tuck_sim::cloth::ClothParams;
use tuck_sim::scenario;
use tuck_sim::world::{World, INSTANCE_QUILT};

#[test]
fn the_papers_interference_cases_start_with_those_limbs_on_the_quilt() {
    for (name, seed) in [("right_foot_left_arm", 1u64), ("both_arms", 2), ("none", 3)] {
        let s = scenario::load(name).unwrap();
        let t = std::time::Instant::now();
        let mut world = World::from_scenario(&s, seed, ClothParams::default()).unwrap();
        let built = t.elapsed();
        let mut on = world.limbs_on_quilt();
        on.sort_by_key(|l| format!("{l:?}"));
        let mut want = s.on_quilt.clone();
        want.sort_by_key(|l| format!("{l:?}"));
        assert_eq!(on, want, "{name} seed {seed}");
        let cov = world.coverage();
        assert!(!cov.face_covered, "{name}: the face starts uncovered");
        assert!(
            cov.score > 0.0 && cov.score < 100.0,
            "{name}: partly covered, score {}",
            cov.score
        );
        let grid = world.grid();
        assert!(grid.is_well_formed());
        assert!(
            grid.levels.iter().filter(|&&l| l > 0).count() > 500,
            "{name}: the quilt shows in the grid"
        );
        let frame = world.render();
        let quilt_pixels = frame
            .instance
            .iter()
            .filter(|&&i| i == INSTANCE_QUILT)
            .count();
        assert!(
            quilt_pixels > 20_000,
            "{name}: the quilt is in view ({quilt_pixels} px)"
        );
        assert!(
            frame.instance.iter().any(|&i| (2..16).contains(&i)),
            "{name}: the infant is in view"
        );
        eprintln!(
            "{name} seed {seed}: built in {built:?}, score {:.1}, limbs {on:?}",
            cov.score
        );
    }
    let _ = Limb::LeftArm;
}

#[test]
fn every_scenario_lays_exactly_its_limbs_on_the_quilt_across_seeds() {
    for name in scenario::names() {
        let s = scenario::load(name).unwrap();
        for seed in 0..4 {
            let world = World::from_scenario(&s, seed, ClothParams::default()).unwrap();
            let mut on = world.limbs_on_quilt();
            on.sort_by_key(|l| format!("{l:?}"));
            let mut want = s.on_quilt.clone();
            want.sort_by_key(|l| format!("{l:?}"));
            assert_eq!(on, want, "{name} seed {seed}");
            assert!(!world.coverage().face_covered, "{name} seed {seed}");
        }
    }
}
