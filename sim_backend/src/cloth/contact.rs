//! Contacts with the mattress (the plane z = 0) and the static body, with position-based Coulomb friction:
//! a contact that pushed a particle out by d cancels up to μ·d of its tangential slip in that substep, which
//! is the friction impulse μ·N·dt for the normal impulse N·dt that the push implies.

use super::Cloth;
use crate::geometry::Shape;
use crate::math::*;

pub(super) fn resolve(cloth: &mut Cloth, colliders: &[Shape]) {
    let r = cloth.params.thickness_m;
    let mu_ground = cloth.params.friction;
    let mu_body = cloth.params.body_friction;
    let bounds: Vec<(V3, V3)> = colliders
        .iter()
        .map(|s| {
            let (lo, hi) = s.aabb();
            (sub(lo, [r; 3]), add(hi, [r; 3]))
        })
        .collect();
    for k in 0..cloth.pos.len() {
        if cloth.inv_mass[k] == 0.0 {
            continue;
        }
        let mut p = cloth.pos[k];
        let prev = cloth.prev[k];
        for (shape, (lo, hi)) in colliders.iter().zip(&bounds) {
            if p[0] < lo[0]
                || p[1] < lo[1]
                || p[2] < lo[2]
                || p[0] > hi[0]
                || p[1] > hi[1]
                || p[2] > hi[2]
            {
                continue;
            }
            let (d, n) = shape.distance(p);
            if d < r {
                let push = r - d;
                p = add(p, scale(n, push));
                p = with_friction(p, prev, n, mu_body * push);
            }
        }
        let mut budget = cloth.press_budget[k];
        if p[2] < r {
            budget += mu_ground * (r - p[2]);
            p[2] = r;
        }
        if budget > 0.0 {
            p = with_friction(p, prev, [0.0, 0.0, 1.0], budget);
        }
        cloth.pos[k] = p;
    }
}

/// Cancels up to `budget` metres of the slip of `p` (since `prev`) tangential to the unit normal `n`.
#[inline]
fn with_friction(p: V3, prev: V3, n: V3, budget: f32) -> V3 {
    let motion = sub(p, prev);
    let tangential = sub(motion, scale(n, dot(motion, n)));
    let slip = norm(tangential);
    if slip <= budget {
        sub(p, tangential)
    } else {
        sub(p, scale(tangential, budget / slip))
    }
}
