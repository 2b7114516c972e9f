use tuck_sim::body::Part;
use tuck_sim::cloth::ClothParams;
use tuck_sim::geometry::Shape;
use tuck_sim::manipulate::PickPlace;
use tuck_sim::scenario;
use tuck_sim::world::World;
fn seg(w: &World, p: Part) -> ([f32; 3], [f32; 3], f32) {
    match w.body.shape(p) {
        Shape::Capsule { a, b, radius } => (*a, *b, *radius),
        _ => panic!(),
    }
}
fn nearest(w: &World, t: [f32; 2]) -> [f32; 3] {
    w.cloth
        .pos
        .iter()
        .copied()
        .min_by(|a, b| {
            let d = |p: &[f32; 3]| (p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2);
            d(a).total_cmp(&d(b))
        })
        .unwrap()
}
fn drag(w: &mut World, from: [f32; 3], to: [f32; 2], lift: f32) {
    if let Some(k) = w.grasp(from[0], from[1], 0.03) {
        w.run(PickPlace {
            particle: k,
            release: to,
            lift_z: lift,
            release_z: lift / 3.0,
            speed: 0.3,
            settle_s: 1.5,
            rest_energy: Some(2e-5),
        });
    }
}
fn main() {
    let s = scenario::load("right_foot").unwrap();
    for seed in [4u64, 1, 2] {
        for strategy in 0..4 {
            let mut w = World::from_scenario(&s, seed, ClothParams::default()).unwrap();
            let (knee, ankle, r) = seg(&w, Part::RightShin);
            let (heel, toe, _) = seg(&w, Part::RightFoot);
            let dir = [ankle[0] - knee[0], ankle[1] - knee[1]];
            let len = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
            let dir = [dir[0] / len, dir[1] / len];
            let side = [-dir[1], dir[0]];
            let mut actions = 0;
            for _ in 0..2 {
                if w.limbs_on_quilt().is_empty() {
                    break;
                }
                actions += 1;
                match strategy {
                    // beside the shin, pulled along the leg past the toes
                    0 => {
                        let f = nearest(
                            &w,
                            [
                                (knee[0] + ankle[0]) / 2.0 + side[0] * (r + 0.02),
                                (knee[1] + ankle[1]) / 2.0 + side[1] * (r + 0.02),
                            ],
                        );
                        drag(&mut w, f, [f[0] + dir[0] * 0.3, f[1] + dir[1] * 0.3], 0.15);
                    }
                    // just beyond the toes, pulled along the leg
                    1 => {
                        let f = nearest(&w, [toe[0] + dir[0] * 0.03, toe[1] + dir[1] * 0.03]);
                        drag(
                            &mut w,
                            f,
                            [f[0] + dir[0] * 0.25, f[1] + dir[1] * 0.25],
                            0.15,
                        );
                    }
                    // beside the shin, lifted high ("vertically") and laid beside
                    2 => {
                        let f = nearest(
                            &w,
                            [
                                (knee[0] + ankle[0]) / 2.0 + side[0] * (r + 0.02),
                                (knee[1] + ankle[1]) / 2.0 + side[1] * (r + 0.02),
                            ],
                        );
                        drag(
                            &mut w,
                            f,
                            [f[0] + side[0] * 0.1, f[1] + side[1] * 0.1],
                            0.35,
                        );
                    }
                    // both sides of the shin, along the leg
                    _ => {
                        for sgn in [-1.0f32, 1.0] {
                            let f = nearest(
                                &w,
                                [
                                    (knee[0] + ankle[0]) / 2.0 + sgn * side[0] * (r + 0.02),
                                    (knee[1] + ankle[1]) / 2.0 + sgn * side[1] * (r + 0.02),
                                ],
                            );
                            drag(&mut w, f, [f[0] + dir[0] * 0.3, f[1] + dir[1] * 0.3], 0.15);
                        }
                    }
                }
            }
            let cov = w.coverage();
            let ymax = w.cloth.pos.iter().map(|p| p[1]).fold(f32::MIN, f32::max);
            let zmax = w.cloth.pos.iter().map(|p| p[2]).fold(f32::MIN, f32::max);
            println!("seed {seed} strategy {strategy}: after {actions} rounds on quilt {:?}, score {:.1}, face {}, quilt ymax {ymax:.2} zmax {zmax:.2} head {:?}", w.limbs_on_quilt(), cov.score, cov.face_covered, w.body.shape(Part::Head).aabb());
        }
    }
}
