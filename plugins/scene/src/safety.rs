//! The safety envelope every manipulation passes before it reaches a backend: grasp and release on the bed,
//! a lift the arm may use, no grasp near the face and no release over it. The infant's safety outranks every
//! score, so the check knows nothing about planners and trusts none of them.

use crate::geometry::pixel_to_world;
use crate::sweep::Sweep;
use tuck_api::{Camera, DepthImage, Keypoints, Manipulation, Target, Workspace};

/// COCO-WholeBody face keypoints: nose, eyes, ears.
pub const FACE_KEYPOINTS: [usize; 5] = [0, 1, 2, 3, 4];

/// Limits of [`check`]; the `Execute` node sets each from a tree parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct SafetyEnvelope {
    /// The bed: grasp and release must lie inside it, shrunk by `margin_m`.
    pub workspace: Workspace,
    pub margin_m: f64,
    pub min_lift_m: f64,
    pub max_lift_m: f64,
    /// No grasp within this distance of the face region (the keep-out around the head keypoints).
    pub grasp_keep_out_m: f64,
    /// No release within this distance of it: a released corner falls and slides a little further.
    pub release_keep_out_m: f64,
}

/// The head seen from above: the world (x, y) of the visible face keypoints. A grasp's distance to the face
/// is its distance to the nearest of them.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceRegion {
    pub points: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Violation {
    #[error("the manipulation has a non-finite number: {0:?}")]
    NotFinite(Manipulation),
    #[error("{which} at ({x:.3}, {y:.3}) m is off the bed workspace (centre ({cx:.3}, {cy:.3}), side {size:.3} m, margin {margin:.3} m)")]
    OffBed {
        which: &'static str,
        x: f64,
        y: f64,
        cx: f64,
        cy: f64,
        size: f64,
        margin: f64,
    },
    #[error("lift {lift:.3} m is outside [{min:.3}, {max:.3}] m")]
    Lift { lift: f64, min: f64, max: f64 },
    #[error(
        "grasp at ({x:.3}, {y:.3}) m is {distance:.3} m from the face (keep-out {keep_out:.3} m)"
    )]
    GraspNearFace {
        x: f64,
        y: f64,
        distance: f64,
        keep_out: f64,
    },
    #[error(
        "release at ({x:.3}, {y:.3}) m is {distance:.3} m from the face (keep-out {keep_out:.3} m)"
    )]
    ReleaseOverFace {
        x: f64,
        y: f64,
        distance: f64,
        keep_out: f64,
    },
    #[error("no face is known: without the head's position no manipulation is safe")]
    NoFace,
    #[error("the pull ({dx:.3}, {dy:.3}) m{} would drag the quilt to {distance:.3} m from the face (keep-out {keep_out:.3} m)", after_pulls(*earlier))]
    DragsQuiltOverFace {
        dx: f64,
        dy: f64,
        /// The plan's pulls before this one, whose shares the quilt may already have moved by.
        earlier: usize,
        distance: f64,
        keep_out: f64,
    },
}

fn after_pulls(earlier: usize) -> String {
    match earlier {
        0 => String::new(),
        1 => ", after the plan's first pull,".into(),
        n => format!(", after the plan's {n} earlier pulls,"),
    }
}

/// Where the quilt lies now, world (x, y) of a sample of its pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct QuiltFootprint {
    pub points: Vec<[f64; 2]>,
}

impl QuiltFootprint {
    /// Every `stride`-th pixel of the mask (both axes) with a depth reading, lifted to the world.
    pub fn from_mask(
        mask: &tuck_api::Mask,
        depth: &DepthImage,
        camera: &Camera,
        stride: usize,
    ) -> QuiltFootprint {
        let mut points = Vec::new();
        let (w, h) = (mask.width as usize, mask.height as usize);
        for row in (0..h).step_by(stride.max(1)) {
            for col in (0..w).step_by(stride.max(1)) {
                if mask.data.get(row * w + col) != Some(&1) {
                    continue;
                }
                let (u, v) = (col as f64 + 0.5, row as f64 + 0.5);
                if let Some(d) = depth_at(depth, u, v) {
                    let p = pixel_to_world(camera, u, v, d);
                    points.push([p.x, p.y]);
                }
            }
        }
        QuiltFootprint { points }
    }
}

/// Keep-outs both the planners and `Execute` default to, so that a plan the planner passes is a plan the
/// envelope passes (a planner may keep a wider margin, never a narrower one).
pub const DRAG_KEEP_OUT_M: f64 = 0.03;
/// Face keypoints scored at least this place the face, for the planners and the envelope alike.
pub const FACE_MIN_SCORE: f64 = 0.3;

/// The model-free drag rule for a plan: the quilt as it lies, each part moved by any share of each pull
/// so far (see [`crate::sweep`]), stays `keep_out` from the face all the way (a part already nearer may
/// come no nearer). A dragged quilt's parts move
/// by at most about the grasp's displacement, so a plan that passes cannot put cloth on the face however
/// the cloth shares the pulls. The error names the first step whose pull breaks the rule.
pub fn check_plan_drag(
    envelope: &SafetyEnvelope,
    steps: &[Manipulation],
    quilt: &QuiltFootprint,
    face: &FaceRegion,
    keep_out: f64,
) -> Result<(), (usize, Violation)> {
    let mut pulls = Vec::with_capacity(steps.len());
    for (k, m) in steps.iter().enumerate() {
        let (g, r) = (
            target_xy(&m.grasp, &envelope.workspace),
            target_xy(&m.release, &envelope.workspace),
        );
        let (dx, dy) = (r.0 - g.0, r.1 - g.1);
        pulls.push([dx, dy]);
        if let Some(distance) = Sweep::new(&pulls).breach(&quilt.points, &face.points, keep_out) {
            return Err((
                k,
                Violation::DragsQuiltOverFace {
                    dx,
                    dy,
                    earlier: k,
                    distance,
                    keep_out,
                },
            ));
        }
    }
    Ok(())
}

/// [`check_plan_drag`] for one manipulation.
pub fn check_drag(
    envelope: &SafetyEnvelope,
    m: &Manipulation,
    quilt: &QuiltFootprint,
    face: &FaceRegion,
    keep_out: f64,
) -> Result<(), Violation> {
    check_plan_drag(envelope, std::slice::from_ref(m), quilt, face, keep_out).map_err(|(_, v)| v)
}

/// Whether a pull of (dx, dy) keeps the drag rule with `keep_out` (for nodes that shorten a pull until it
/// does): cloth beside the nose pulled past the head sweeps over the face even though it ends clear of it.
pub fn drag_allowed(
    quilt: &QuiltFootprint,
    face: &FaceRegion,
    dx: f64,
    dy: f64,
    keep_out: f64,
) -> bool {
    Sweep::new(&[[dx, dy]]).clears(&quilt.points, &face.points, keep_out)
}

/// How near the quilt lies to the face now.
pub fn quilt_face_distance(quilt: &QuiltFootprint, face: &FaceRegion) -> f64 {
    Sweep::new(&[]).clearance(&quilt.points, &face.points)
}

/// Where a target lies in the world, (x, y) metres.
pub fn target_xy(target: &Target, workspace: &Workspace) -> (f64, f64) {
    match *target {
        Target::World { x, y, .. } => (x, y),
        Target::Grid { x, y } => workspace.grid_to_world(x, y),
    }
}

impl FaceRegion {
    /// The face keypoints scored at least `min_score` lifted to the world through the depth image; a
    /// keypoint without a depth reading there is placed at the median depth of the others (the head is
    /// one object). `None` when no face keypoint is seen at all.
    pub fn from_keypoints(
        kp: &Keypoints,
        depth: &DepthImage,
        camera: &Camera,
        min_score: f32,
    ) -> Option<FaceRegion> {
        let seen: Vec<(f64, f64, Option<f64>)> = FACE_KEYPOINTS
            .iter()
            .filter_map(|&k| kp.seen(k, min_score))
            .map(|[u, v]| (u, v, depth_at(depth, u, v)))
            .collect();
        let mut depths: Vec<f64> = seen.iter().filter_map(|s| s.2).collect();
        if depths.is_empty() {
            return None;
        }
        depths.sort_by(f64::total_cmp);
        let median = depths[depths.len() / 2];
        let points = seen
            .iter()
            .map(|&(u, v, d)| {
                let w = pixel_to_world(camera, u, v, d.unwrap_or(median));
                [w.x, w.y]
            })
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .collect::<Vec<_>>();
        (!points.is_empty()).then_some(FaceRegion { points })
    }

    /// The largest horizontal distance between two face points, metres: the face's size as seen.
    pub fn extent(&self) -> f64 {
        self.points
            .iter()
            .flat_map(|p| {
                self.points
                    .iter()
                    .map(move |q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
            })
            .fold(0.0, f64::max)
    }

    /// Horizontal distance from (x, y) to the nearest face point.
    pub fn distance(&self, x: f64, y: f64) -> f64 {
        self.points
            .iter()
            .map(|p| ((p[0] - x).powi(2) + (p[1] - y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min)
    }
}

/// A valid depth reading at continuous pixel (u, v), metres.
pub fn depth_at(depth: &DepthImage, u: f64, v: f64) -> Option<f64> {
    if !(u.is_finite() && v.is_finite()) || u < 0.0 || v < 0.0 {
        return None;
    }
    let (col, row) = (u.floor() as usize, v.floor() as usize);
    if col >= depth.width as usize || row >= depth.height as usize {
        return None;
    }
    let d = f64::from(*depth.data.get(row * depth.width as usize + col)?);
    (d.is_finite() && d > 0.0).then_some(d)
}

/// Whether the manipulation may run. `face`: `None` when the face is not known, which refuses everything.
pub fn check(
    envelope: &SafetyEnvelope,
    m: &Manipulation,
    face: Option<&FaceRegion>,
) -> Result<(), Violation> {
    let ws = &envelope.workspace;
    let grasp = target_xy(&m.grasp, ws);
    let release = target_xy(&m.release, ws);
    let numbers = [
        grasp.0,
        grasp.1,
        release.0,
        release.1,
        m.lift_m,
        m.speed_mps,
    ];
    if !numbers.iter().all(|v| v.is_finite()) {
        return Err(Violation::NotFinite(m.clone()));
    }
    let half = ws.size / 2.0 - envelope.margin_m;
    for (which, (x, y)) in [("grasp", grasp), ("release", release)] {
        if (x - ws.center_x).abs() > half || (y - ws.center_y).abs() > half {
            return Err(Violation::OffBed {
                which,
                x,
                y,
                cx: ws.center_x,
                cy: ws.center_y,
                size: ws.size,
                margin: envelope.margin_m,
            });
        }
    }
    if !(envelope.min_lift_m..=envelope.max_lift_m).contains(&m.lift_m) {
        return Err(Violation::Lift {
            lift: m.lift_m,
            min: envelope.min_lift_m,
            max: envelope.max_lift_m,
        });
    }
    let face = face.ok_or(Violation::NoFace)?;
    let d = face.distance(grasp.0, grasp.1);
    if d < envelope.grasp_keep_out_m {
        return Err(Violation::GraspNearFace {
            x: grasp.0,
            y: grasp.1,
            distance: d,
            keep_out: envelope.grasp_keep_out_m,
        });
    }
    let d = face.distance(release.0, release.1);
    if d < envelope.release_keep_out_m {
        return Err(Violation::ReleaseOverFace {
            x: release.0,
            y: release.1,
            distance: d,
            keep_out: envelope.release_keep_out_m,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn envelope() -> SafetyEnvelope {
        SafetyEnvelope {
            workspace: Workspace {
                center_x: 0.0,
                center_y: 0.0,
                size: 0.9,
            },
            margin_m: 0.0,
            min_lift_m: 0.02,
            max_lift_m: 0.4,
            grasp_keep_out_m: 0.05,
            release_keep_out_m: 0.1,
        }
    }

    fn world(x: f64, y: f64) -> Target {
        Target::World { x, y, z: 0.0 }
    }

    fn face() -> FaceRegion {
        FaceRegion {
            points: vec![[0.0, 0.3], [0.03, 0.32], [-0.03, 0.32]],
        }
    }

    #[test]
    fn a_face_spans_the_widest_pair_of_its_points() {
        assert!((face().extent() - 0.06).abs() < 1e-12);
        let one = FaceRegion {
            points: vec![[0.1, 0.2]],
        };
        assert_eq!(one.extent(), 0.0);
    }

    /// Property: over random manipulations, `check` passes exactly those that keep every rule — checked
    /// against the rules written out independently here.
    #[test]
    fn random_manipulations_pass_only_when_every_rule_holds() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let (env, face) = (envelope(), face());
        let (mut passed, mut refused) = (0, 0);
        for _ in 0..20_000 {
            let m = Manipulation {
                grasp: world(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)),
                release: if rng.random_bool(0.5) {
                    world(rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6))
                } else {
                    Target::Grid {
                        x: rng.random_range(-10.0..74.0),
                        y: rng.random_range(-10.0..74.0),
                    }
                },
                lift_m: rng.random_range(-0.1..0.6),
                speed_mps: 0.3,
            };
            let (g, r) = (
                target_xy(&m.grasp, &env.workspace),
                target_xy(&m.release, &env.workspace),
            );
            let on_bed = |p: (f64, f64)| p.0.abs() <= 0.45 && p.1.abs() <= 0.45;
            let near = |p: (f64, f64), k: f64| {
                face.points
                    .iter()
                    .any(|f| ((f[0] - p.0).powi(2) + (f[1] - p.1).powi(2)).sqrt() < k)
            };
            let ok = on_bed(g)
                && on_bed(r)
                && (0.02..=0.4).contains(&m.lift_m)
                && !near(g, 0.05)
                && !near(r, 0.1);
            let verdict = check(&env, &m, Some(&face));
            assert_eq!(verdict.is_ok(), ok, "{m:?}: {verdict:?}");
            if ok {
                passed += 1;
            } else {
                refused += 1;
            }
            // Nothing passes without a known face.
            assert!(check(&env, &m, None).is_err());
        }
        assert!(
            passed > 1000 && refused > 1000,
            "{passed} passed, {refused} refused"
        );
    }

    #[test]
    fn a_drag_that_would_bring_the_quilt_onto_the_face_is_refused() {
        let (env, face) = (envelope(), face());
        // The quilt's top edge 15 cm below the nose (y = 0.15 … 0.0).
        let quilt = QuiltFootprint {
            points: (0..16).map(|i| [0.0, 0.15 - 0.01 * f64::from(i)]).collect(),
        };
        let pull = |dy: f64| Manipulation {
            grasp: world(0.0, 0.0),
            release: world(0.0, dy),
            lift_m: 0.1,
            speed_mps: 0.3,
        };
        assert!(check_drag(&env, &pull(0.05), &quilt, &face, 0.03).is_ok());
        let e = check_drag(&env, &pull(0.13), &quilt, &face, 0.03).unwrap_err();
        assert!(e.to_string().contains("would drag the quilt"), "{e}");
        assert!(check_drag(&env, &pull(-0.3), &quilt, &face, 0.03).is_ok());
        // Ending 18 cm beyond the face does not make a pull safe: the quilt sweeps over it on the way.
        assert!(
            check_drag(&env, &pull(0.5), &quilt, &face, 0.03).is_err(),
            "swept over the face"
        );
    }

    #[test]
    fn each_rule_names_its_reason() {
        let (env, face) = (envelope(), face());
        let m = |g: (f64, f64), r: (f64, f64), lift: f64| Manipulation {
            grasp: world(g.0, g.1),
            release: world(r.0, r.1),
            lift_m: lift,
            speed_mps: 0.3,
        };
        assert!(check(&env, &m((0.0, 0.0), (0.0, -0.2), 0.1), Some(&face)).is_ok());
        let e = check(&env, &m((0.0, 0.27), (0.0, -0.2), 0.1), Some(&face)).unwrap_err();
        assert!(matches!(e, Violation::GraspNearFace { .. }), "{e}");
        assert!(e.to_string().contains("from the face"));
        let e = check(&env, &m((0.0, 0.0), (0.02, 0.25), 0.1), Some(&face)).unwrap_err();
        assert!(matches!(e, Violation::ReleaseOverFace { .. }), "{e}");
        let e = check(&env, &m((0.5, 0.0), (0.0, 0.0), 0.1), Some(&face)).unwrap_err();
        assert!(
            e.to_string()
                .contains("grasp at (0.500, 0.000) m is off the bed"),
            "{e}"
        );
        let e = check(&env, &m((0.0, 0.0), (0.0, -0.2), 0.5), Some(&face)).unwrap_err();
        assert!(matches!(e, Violation::Lift { .. }), "{e}");
        let e = check(&env, &m((f64::NAN, 0.0), (0.0, -0.2), 0.1), Some(&face)).unwrap_err();
        assert!(matches!(e, Violation::NotFinite(_)), "{e}");
    }
}
