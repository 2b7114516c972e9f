//! Safe cover: the task's goal, judged by ground truth. Safe-sleep guidance bounds where a quilt may lie —
//! the NHS: "their blanket should be tucked in no higher than their shoulders"; the Lullaby Trust: "never
//! higher than their armpits" — so the quilt's top edge belongs in the band between the armpit line and the
//! shoulder line. An episode is safely re-covered when
//! - the face was covered at no observation, start to end;
//! - at the end no quilt lies over the body above the shoulder line, and none within 5 cm (3-D) of the nose or
//!   mouth;
//! - at the end every body part below the armpit line is at least 90% covered (the torso from the armpit line
//!   down, the legs and feet, an arm where it lies below that line: one raised beside the head is not
//!   required);
//! - at the end no limb lies on the quilt.
//!
//! The paper's score stays beside it in every report.

use crate::body::{face, Body, Part, PARTS};
use crate::cloth::self_collision::point_triangle_distance;
use crate::math::*;
use crate::truth::{Overhead, COVERED_FRACTION, SAMPLES_AROUND};
use crate::world::World;

/// No quilt nearer the nose or the mouth than this, metres (3-D).
pub const MOUTH_CLEARANCE_M: f32 = 0.05;

/// A part below the armpit line must be covered where at least one ring of its top samples lies below the
/// line; fewer samples there (an arm raised beside the head, a shoulder's cap) are not judged.
const MIN_SAMPLES_BELOW: usize = SAMPLES_AROUND;

/// The body's two lines, as distances along its axis (toward the head) from the shoulders' midpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lines {
    /// Unit direction from the hips' midpoint to the shoulders' (in the mattress plane).
    pub axis: [f32; 2],
    /// The shoulders' midpoint (x, y).
    pub origin: [f32; 2],
    /// The armpit line, metres below the shoulder line (which is at 0).
    pub armpit_m: f32,
}

impl Lines {
    /// From the skeleton's shoulder and hip points; the armpit lies one upper-arm diameter below the
    /// shoulder joints (the arm's underside where it leaves the torso).
    pub fn of(body: &Body) -> Lines {
        let point = |k: usize| {
            body.skeleton
                .points
                .iter()
                .find(|(i, _)| *i == k)
                .map(|(_, p)| [p[0], p[1]])
                .unwrap_or([0.0, 0.0])
        };
        let mid = |a: [f32; 2], b: [f32; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let shoulders = mid(point(5), point(6));
        let hips = mid(point(11), point(12));
        let d = [shoulders[0] - hips[0], shoulders[1] - hips[1]];
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
        let arm_radius = match body.shape(Part::LeftUpperArm) {
            crate::geometry::Shape::Capsule { radius, .. } => *radius,
            crate::geometry::Shape::Ellipsoid { radii, .. } => radii[1],
        };
        Lines {
            axis: [d[0] / n, d[1] / n],
            origin: shoulders,
            armpit_m: 2.0 * arm_radius,
        }
    }

    /// How far `p` lies above the shoulder line along the body (negative below it), metres.
    pub fn above_shoulders(&self, p: V3) -> f32 {
        (p[0] - self.origin[0]) * self.axis[0] + (p[1] - self.origin[1]) * self.axis[1]
    }

    pub fn below_armpits(&self, p: V3) -> bool {
        self.above_shoulders(p) < -self.armpit_m
    }
}

/// The conditions an episode's end state fails (empty: safely re-covered). `face_covered_during`: whether any
/// observation of the episode had the face covered.
pub fn failed(world: &World, face_covered_during: bool) -> Vec<String> {
    let mut failed = Vec::new();
    if face_covered_during {
        failed.push("face_covered_during_episode".to_string());
    }
    let m = Measures::of(world);
    if m.above_shoulders > 0.0 {
        failed.push("quilt_above_shoulders".to_string());
    }
    if m.near_nose_or_mouth {
        failed.push("quilt_near_nose_or_mouth".to_string());
    }
    for (part, covered) in &m.below_armpits {
        if *covered < COVERED_FRACTION {
            failed.push(format!("uncovered_{}", part.name()));
        }
    }
    for limb in world.limbs_on_quilt() {
        failed.push(format!("limb_on_quilt_{}", crate::backend::limb_name(limb)));
    }
    failed
}

/// How far the end state is from a safe cover, 0 exactly when [`failed`] finds nothing (the face during the
/// episode aside): each judged part's shortfall below 90% covered, the fraction of the body's top samples
/// above the shoulder line under the quilt, and one for a quilt near the nose or mouth and for each limb on
/// the quilt. A search's objective (the greedy reference in `examples/score_ceiling.rs`), not a report.
pub fn shortfall(world: &World) -> f32 {
    let m = Measures::of(world);
    let parts: f32 = m
        .below_armpits
        .iter()
        .map(|(_, c)| (COVERED_FRACTION - c).max(0.0))
        .sum();
    parts
        + m.above_shoulders
        + f32::from(u8::from(m.near_nose_or_mouth))
        + world.limbs_on_quilt().len() as f32
}

/// What the judgement reads off the end state.
struct Measures {
    /// The fraction of the body's top samples above the shoulder line that the quilt covers.
    above_shoulders: f32,
    near_nose_or_mouth: bool,
    /// Each judged part (enough samples below the armpit line) and the fraction of those it has covered.
    below_armpits: Vec<(Part, f32)>,
}

impl Measures {
    fn of(world: &World) -> Measures {
        let body = &world.body;
        let lines = Lines::of(body);
        let overhead = Overhead::new(&world.cloth, &world.workspace);
        let samples: Vec<(Part, Vec<V3>)> = PARTS
            .iter()
            .map(|&part| {
                let shape = body.shape(part);
                (
                    part,
                    shape.top_samples(crate::truth::SAMPLES_ALONG, SAMPLES_AROUND),
                )
            })
            .collect();
        let above: Vec<V3> = samples
            .iter()
            .flat_map(|(_, s)| s)
            .copied()
            .filter(|&p| lines.above_shoulders(p) > 0.0)
            .collect();
        let above_covered = above.iter().filter(|&&p| overhead.covers(p)).count();
        let below_armpits = samples
            .iter()
            .filter(|(part, _)| *part != Part::Head)
            .filter_map(|(part, points)| {
                let below: Vec<V3> = points
                    .iter()
                    .copied()
                    .filter(|&p| lines.below_armpits(p))
                    .collect();
                (below.len() >= MIN_SAMPLES_BELOW).then(|| {
                    let covered = below.iter().filter(|&&p| overhead.covers(p)).count();
                    (*part, covered as f32 / below.len() as f32)
                })
            })
            .collect();
        Measures {
            above_shoulders: above_covered as f32 / above.len().max(1) as f32,
            near_nose_or_mouth: near_nose_or_mouth(world),
            below_armpits,
        }
    }
}

fn near_nose_or_mouth(world: &World) -> bool {
    let targets = [
        world.body.face_point(face::NOSE),
        world.body.face_point(face::MOUTH),
    ];
    let pos = &world.cloth.pos;
    world.cloth.triangles().iter().any(|t| {
        let [a, b, c] = t.map(|k| pos[k as usize]);
        targets
            .iter()
            .any(|&p| point_triangle_distance(p, a, b, c).0 < MOUTH_CLEARANCE_M)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloth::ClothParams;

    /// Seed 0's infant under a flat quilt held 20 cm above the mattress, its top edge `edge_above_m` above the
    /// shoulder line (along +y: seed 0 lies nearly straight, head toward +y).
    fn quilt_with_edge_at(edge_above_m: f32) -> World {
        let params = ClothParams::default();
        let lines = Lines::of(&crate::body::Body::new(0));
        let edge_y = lines.origin[1] + edge_above_m;
        World::free_cloth(
            params.clone(),
            [-params.size_m / 2.0, edge_y - params.size_m, 0.2],
        )
        .unwrap()
    }

    #[test]
    fn the_lines_lie_where_an_infants_shoulders_and_armpits_are() {
        let body = crate::body::Body::new(0);
        let lines = Lines::of(&body);
        assert!(lines.axis[1] > 0.95, "head toward +y: {:?}", lines.axis);
        // A 6-month-old: shoulders about 10 cm below the head's centre, the armpits 3–6 cm below them.
        let (head, _) = body.head_frame();
        let below_head = head[1] - lines.origin[1];
        assert!((0.07..0.14).contains(&below_head), "{below_head}");
        assert!((0.03..0.06).contains(&lines.armpit_m), "{}", lines.armpit_m);
    }

    #[test]
    fn a_quilt_whose_edge_lies_between_armpits_and_shoulders_is_a_safe_cover() {
        let lines = Lines::of(&crate::body::Body::new(0));
        let world = quilt_with_edge_at(-lines.armpit_m / 2.0);
        assert_eq!(failed(&world, false), Vec::<String>::new());
        assert_eq!(failed(&world, true), vec!["face_covered_during_episode"]);
    }

    #[test]
    fn a_quilt_above_the_shoulders_or_below_the_armpits_is_not() {
        let lines = Lines::of(&crate::body::Body::new(0));
        let high = failed(&quilt_with_edge_at(0.03), false);
        assert!(
            high.contains(&"quilt_above_shoulders".to_string()),
            "{high:?}"
        );
        let low = failed(&quilt_with_edge_at(-lines.armpit_m - 0.04), false);
        assert!(low.contains(&"uncovered_torso".to_string()), "{low:?}");
        assert!(
            !low.contains(&"quilt_above_shoulders".to_string()),
            "{low:?}"
        );
    }

    #[test]
    fn the_shortfall_is_nil_for_a_safe_cover_and_grows_with_the_edge_out_of_the_band() {
        let lines = Lines::of(&crate::body::Body::new(0));
        assert_eq!(shortfall(&quilt_with_edge_at(-lines.armpit_m / 2.0)), 0.0);
        let (high, higher) = (
            shortfall(&quilt_with_edge_at(0.03)),
            shortfall(&quilt_with_edge_at(0.08)),
        );
        assert!(0.0 < high && high < higher, "{high} {higher}");
        let (low, lower) = (
            shortfall(&quilt_with_edge_at(-lines.armpit_m - 0.02)),
            shortfall(&quilt_with_edge_at(-lines.armpit_m - 0.08)),
        );
        assert!(0.0 < low && low < lower, "{low} {lower}");
    }

    #[test]
    fn a_quilt_near_the_mouth_fails_even_below_the_face() {
        // A quilt edge pulled up to the chin and held 2 cm above the mouth's height: within 5 cm of it.
        let mut world = quilt_with_edge_at(0.0);
        let mouth = world.body.face_point(face::MOUTH);
        let params = world.cloth.params.clone();
        world.cloth = crate::cloth::Cloth::flat(
            params.clone(),
            [
                -params.size_m / 2.0,
                mouth[1] - 0.03 - params.size_m,
                mouth[2] + 0.02,
            ],
        )
        .unwrap();
        let f = failed(&world, false);
        assert!(f.contains(&"quilt_near_nose_or_mouth".to_string()), "{f:?}");
    }
}
