//! Physics checks against closed-form answers: free fall, a cantilever's tip deflection, friction on an
//! incline; and the cloth's own promises: folds rest at the cloth's thickness, nothing explodes.
//! The benchmark (`cargo bench -p tuck-sim`) runs thousands of random actions.

use rand::{Rng, SeedableRng};
use tuck_sim::cloth::{Cloth, ClothParams, StepParams};
use tuck_sim::manipulate::{grasp_particle, Motion, PickPlace};

fn run(cloth: &mut Cloth, step: &StepParams, seconds: f32) {
    let steps = (seconds / step.dt).round() as usize;
    for _ in 0..steps {
        cloth.substep(step, &[], None);
    }
}

fn mean_z(cloth: &Cloth) -> f32 {
    cloth.pos.iter().map(|p| p[2]).sum::<f32>() / cloth.pos.len() as f32
}

#[test]
fn free_fall_matches_g_within_two_percent() {
    let params = ClothParams {
        n: 8,
        air_drag: 0.0,
        self_collision: false,
        ..ClothParams::default()
    };
    let mut cloth = Cloth::flat(params, [0.0, 0.0, 10.0]).unwrap();
    let step = StepParams::default();
    let t = 0.5;
    run(&mut cloth, &step, t);
    let fallen = 10.0 - mean_z(&cloth);
    let g_measured = 2.0 * fallen / (t * t);
    assert!(
        (g_measured - 9.81).abs() / 9.81 < 0.02,
        "measured g = {g_measured}"
    );
}

/// Tip deflection of a square plate clamped along one edge (its first two particle columns, so the slope at
/// the root is zero), after it has come to rest.
fn cantilever_deflection(params: ClothParams, step: &StepParams) -> f32 {
    let n = params.n;
    let mut plate = Cloth::flat(params, [0.0, 0.0, 1.0]).unwrap();
    for i in 0..n {
        for j in 0..2 {
            let k = plate.index(i, j);
            plate.hold(k);
        }
    }
    run(&mut plate, step, 6.0);
    1.0 - (0..n)
        .map(|i| plate.pos[plate.index(i, n - 1)][2])
        .sum::<f32>()
        / n as f32
}

#[test]
fn cantilever_tip_deflection_matches_the_beam_formula() {
    // A plate bends like a strip of any width: δ = q L⁴ / (8 EI) per unit width, q = ρ_A g, EI = D.
    // Converged solver (many iterations): this checks the mapping from D to the bending constraints.
    let (length, density, bend) = (0.5f32, 0.6f32, 1.2f32);
    let params = ClothParams {
        n: 11,
        size_m: length,
        mass_kg: density * length * length,
        bend_nm: bend,
        stretch_n_per_m: 50_000.0,
        self_collision: false,
        air_drag: 5.0,
        ..ClothParams::default()
    };
    let free_length = length - params.spacing();
    let expected = density * 9.81 * free_length.powi(4) / (8.0 * bend);
    assert!(expected < 0.1 * free_length, "small-deflection regime");
    let converged = StepParams {
        iterations: 50,
        ..StepParams::default()
    };
    let deflection = cantilever_deflection(params, &converged);
    assert!(
        (deflection - expected).abs() / expected < 0.2,
        "tip deflection {deflection:.5} m, beam formula {expected:.5} m"
    );
}

#[test]
fn the_default_quilt_bends_as_its_converged_solution_with_one_iteration() {
    // One iteration per substep is exact only while bending is compliant relative to the particle masses
    // (ρ_A h⁴ / (6 D dt²) ≳ 1, about 5 for the default quilt). Check the production setting against the
    // converged solver on a cantilever of the default material.
    // A 12×12 patch of the default quilt: the same spacing, hence the same particle masses and regime.
    let quilt = ClothParams::default();
    let size = 11.0 * quilt.spacing();
    let params = ClothParams {
        n: 12,
        size_m: size,
        mass_kg: quilt.mass_kg * (size / quilt.size_m).powi(2),
        self_collision: false,
        ..quilt
    };
    let production = cantilever_deflection(params.clone(), &StepParams::default());
    let converged = cantilever_deflection(
        params,
        &StepParams {
            iterations: 50,
            ..StepParams::default()
        },
    );
    assert!(converged > 0.005, "the strip bends visibly ({converged})");
    assert!(
        (production - converged).abs() / converged < 0.15,
        "one iteration {production:.4} m vs converged {converged:.4} m"
    );
}

#[test]
fn a_quilt_held_by_a_corner_hangs_without_stretching_like_rubber() {
    let params = ClothParams {
        self_collision: false,
        ..ClothParams::default()
    };
    let size = params.size_m;
    let mut cloth = Cloth::flat(params, [0.0, 0.0, 1.0]).unwrap();
    let step = StepParams::default();
    let corner = cloth.index(0, 0);
    let at = cloth.pos[corner];
    for _ in 0..(3.0 / step.dt) as usize {
        cloth.substep(&step, &[], Some((corner, at)));
    }
    let far = cloth.pos[cloth.index(cloth.n() - 1, cloth.n() - 1)];
    let span = (0..3).map(|k| (far[k] - at[k]).powi(2)).sum::<f32>().sqrt();
    let diagonal = size * std::f32::consts::SQRT_2;
    assert!(
        span < diagonal * 1.02,
        "diagonal {span:.3} m vs rest {diagonal:.3} m"
    );
    assert!(span > diagonal * 0.9, "it hangs open ({span:.3} m)");
}

#[test]
fn friction_holds_below_the_friction_angle_and_slides_above() {
    let mu = 0.5f32;
    let slide = |angle_deg: f32| -> f32 {
        let params = ClothParams {
            n: 10,
            size_m: 0.2,
            friction: mu,
            air_drag: 0.0,
            self_collision: false,
            ..ClothParams::default()
        };
        let mut cloth = Cloth::flat(params, [0.0, 0.0, 0.005]).unwrap();
        let a = angle_deg.to_radians();
        // Tilting gravity is the same as tilting the plane.
        let step = StepParams {
            gravity: [9.81 * a.sin(), 0.0, -9.81 * a.cos()],
            ..StepParams::default()
        };
        let x0 = cloth.pos.iter().map(|p| p[0]).sum::<f32>();
        run(&mut cloth, &step, 1.0);
        (cloth.pos.iter().map(|p| p[0]).sum::<f32>() - x0) / cloth.pos.len() as f32
    };
    let limit = mu.atan().to_degrees();
    assert!(
        slide(limit - 4.0).abs() < 1e-3,
        "holds below {limit}°: moved {}",
        slide(limit - 4.0)
    );
    let moved = slide(limit + 4.0);
    assert!(moved > 0.05, "slides above {limit}°: moved {moved}");
}

#[test]
fn a_fold_rests_on_the_layer_below_at_the_cloths_thickness() {
    let params = ClothParams {
        n: 20,
        size_m: 0.4,
        ..ClothParams::default()
    };
    let thickness = params.thickness_m;
    let mut cloth = Cloth::flat(params, [-0.2, -0.2, 0.005]).unwrap();
    let step = StepParams::default();
    // Fold the left half over the right: carry the left edge's middle to beyond the centre line.
    let grasp = grasp_particle(&cloth, [-0.2, 0.0], 0.03).unwrap();
    let plan = PickPlace {
        particle: grasp,
        release: [0.1, 0.0],
        lift_z: 0.15,
        release_z: 0.05,
        speed: 0.3,
        settle_s: 1.5,
        rest_energy: None,
    };
    Motion::start(&mut cloth, plan)
        .run(&mut cloth, &step, &[])
        .unwrap();
    assert!(cloth.is_finite());
    let n = cloth.n();
    let mut over = Vec::new();
    for i in 2..n - 2 {
        for j in 0..n / 2 - 2 {
            let p = cloth.pos[cloth.index(i, j)];
            // Carried onto the right half: it lies on the lower layer.
            if p[0] > 0.02 {
                assert!(
                    p[2] > 1.5 * thickness,
                    "folded particle ({i},{j}) at z = {} went through",
                    p[2]
                );
                over.push(p[2]);
            }
        }
    }
    assert!(
        over.len() > 20,
        "the fold happened ({} particles over the other half)",
        over.len()
    );
    over.sort_by(f32::total_cmp);
    let median = over[over.len() / 2];
    assert!(
        (median - 2.0 * thickness).abs() < 0.3 * thickness,
        "the upper layer rests at 2 thicknesses, median z = {median}"
    );
}

#[test]
fn hundreds_of_random_actions_never_explode() {
    // n = 20: coarser grids (edges ≫ 10× the thickness) can tangle in deep crumples; see ClothParams::n.
    let params = ClothParams {
        n: 20,
        ..ClothParams::default()
    };
    let mut cloth = Cloth::flat(params, [-0.35, -0.35, 0.005]).unwrap();
    let step = StepParams::default();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let mut done = 0;
    for _ in 0..200 {
        // Aim near some particle, as a planner would (random points often miss a crumpled cloth).
        let target = cloth.pos[rng.random_range(0..cloth.pos.len())];
        let g = [
            target[0] + rng.random_range(-0.01..0.01),
            target[1] + rng.random_range(-0.01..0.01),
        ];
        let Some(particle) = grasp_particle(&cloth, g, 0.05) else {
            continue;
        };
        let plan = PickPlace {
            particle,
            release: [rng.random_range(-0.45..0.45), rng.random_range(-0.45..0.45)],
            lift_z: rng.random_range(0.05..0.25),
            release_z: 0.03,
            speed: rng.random_range(0.3..0.8),
            settle_s: 1.0,
            rest_energy: Some(1e-5),
        };
        Motion::start(&mut cloth, plan)
            .run(&mut cloth, &step, &[])
            .unwrap();
        assert!(cloth.is_finite());
        for p in &cloth.pos {
            assert!(
                p[2] >= 0.0 && p[2] < 0.45 && p[0].abs() < 2.0 && p[1].abs() < 2.0,
                "{p:?}"
            );
        }
        // Settling is capped at 1 s, so a big drape may still sway (~1e-3 J); an exploding cloth has joules.
        let ke = cloth.kinetic_energy();
        assert!(ke < 0.05, "kinetic energy {ke} J after settling");
        done += 1;
    }
    assert!(done > 180, "{done} actions grasped something");
}
