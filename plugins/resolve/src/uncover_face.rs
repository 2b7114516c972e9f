//! `UncoverFace`, the way back when the face is covered: a plan that grasps the quilt just outside the grasp
//! keep-out below the face and pulls it toward the feet.

use crate::geometry::pixel_to_world;
use crate::primitives::feet_direction;
use crate::primitives::{world_move, Scene};
use crate::safety::{depth_at, FaceRegion};
use nalgebra::Vector2;
use tuck_api::{
    Camera, Context, DepthImage, Manifest, Mask, Node, NodeError, NodeResult, NodeType, Params,
    Plan, Status, Ty, Value,
};

/// How far from a grasp point the gripper still finds cloth (the simulator's and the twin's reach).
const GRASP_REACH_M: f64 = 0.03;

/// Whether the quilt mask has a pixel within `reach` metres of world point `at` (projected at mattress
/// height: the quilt is thin).
pub(crate) fn quilt_within(quilt: &Mask, camera: &Camera, at: (f64, f64), reach: f64) -> bool {
    let Some((u, v, depth)) =
        crate::geometry::world_to_pixel(camera, nalgebra::Point3::new(at.0, at.1, 0.0))
    else {
        return false;
    };
    quilt.any_within(u, v, reach * camera.fx / depth.max(0.1))
}

/// The quilt pixel, lifted to the world, nearest to `nose` among those at least `min_m` from it, not
/// toward the head (along `feet`, from the nose) and outside `keep_out` (a grasp there would be
/// refused); `None` when no quilt lies within 0.25 m.
fn nearest_quilt(
    quilt: &Mask,
    depth: &DepthImage,
    camera: &Camera,
    nose: [f64; 2],
    feet: [f64; 2],
    min_m: f64,
    keep_out: &dyn Fn(f64, f64) -> bool,
) -> Option<(f64, f64)> {
    let mut best: Option<(f64, (f64, f64))> = None;
    let w = quilt.width as usize;
    for (i, _) in quilt
        .data
        .iter()
        .enumerate()
        .filter(|(_, &m)| m == 1)
        .step_by(3)
    {
        let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        let Some(d) = depth_at(depth, u, v) else {
            continue;
        };
        let p = pixel_to_world(camera, u, v, d);
        let (dx, dy) = (p.x - nose[0], p.y - nose[1]);
        let r = (dx * dx + dy * dy).sqrt();
        if r < min_m || r > 0.25 || dx * feet[0] + dy * feet[1] < 0.0 || keep_out(p.x, p.y) {
            continue;
        }
        if best.is_none_or(|b| r < b.0) {
            best = Some((r, (p.x, p.y)));
        }
    }
    best.map(|b| b.1)
}

/// A plan that pulls the quilt off the face toward the feet.
pub struct UncoverFace {
    below_m: f64,
    pull_m: f64,
    lift_m: f64,
    keep_out_m: f64,
    min_face_m: f64,
}

/// Keypoints scored above this count as the face for the grasp's keep-out: the guesses of a face the
/// quilt hides included, as the guard's Execute (`face_min_score: 0.05`) checks them.
const GUESSED_FACE_SCORE: f32 = 0.05;

impl NodeType for UncoverFace {
    fn manifest() -> Manifest {
        Scene::inputs(Manifest::action(
            "UncoverFace",
            "grasps the quilt `below_m` below the face (outside the grasp keep-out) and pulls it `pull_m` toward the feet",
        ))
        .output("plan", Ty::Plan, "one manipulation")
        .param(
            "below_m",
            0.10,
            "grasp this far below the nose along the body (deep in the quilt, not at its edge by the chin)",
        )
        .range(0.05, 0.3)
        .param("pull_m", 0.15, "pull this far toward the feet")
        .range(0.02, 0.5)
        .param("lift_m", 0.1, "gripper altitude")
        .range(0.02, 0.4)
        .param(
            "keep_out_m",
            0.06,
            "the grasp stays this far from every face keypoint, guesses included (Execute's grasp keep-out, 5 cm, plus a margin)",
        )
        .range(0.0, 0.3)
        .param(
            "min_face_m",
            0.02,
            "the face keypoints must span at least this, metres, or the face is not located and nothing moves: BlazePose guessing a face under the quilt shrank it to 18 mm, far from the real one, while over 1745 frames of seen faces (tuning seeds) it put the points at least about 27 mm apart, often with the ears on the cheeks",
        )
        .range(0.0, 0.2)
    }
    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(UncoverFace {
            below_m: p.get("below_m")?,
            pull_m: p.get("pull_m")?,
            lift_m: p.get("lift_m")?,
            keep_out_m: p.get("keep_out_m")?,
            min_face_m: p.get("min_face_m")?,
        })
    }
}

impl Node for UncoverFace {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let scene = Scene::read(ctx)?;
        let view = scene.view();
        let (kp, depth, camera, quilt) =
            (&scene.keypoints, &scene.depth, &scene.camera, &scene.quilt);
        let Ok(feet) = feet_direction(&view, 0.3) else {
            ctx.log("no body axis: cannot tell which way is off the face");
            return Ok(Status::Failure);
        };
        // The nose, even a low-scored guess of it (a covered nose is why this runs).
        let Some(nose) = kp
            .points
            .first()
            .filter(|p| p.score > 0.0 && p.x.is_finite())
        else {
            ctx.log("no nose estimate");
            return Ok(Status::Failure);
        };
        let (u, v) = (f64::from(nose.x), f64::from(nose.y));
        let d = depth_at(depth, u, v).unwrap_or(1.0);
        let n = pixel_to_world(camera, u, v, d);
        // The spot `below_m` down the body from the nose, well inside a quilt over the face or against
        // the chin (grasped at its very edge, the pull drags little cloth and can fold it back up over
        // the head); when the quilt is not there (it lies beside the head), the quilt nearest the face at
        // least `below_m` from the nose and not above it — grasping bare mattress would leave the face as
        // it is.
        let face = FaceRegion::from_keypoints(kp, depth, camera, GUESSED_FACE_SCORE);
        // A face too small to be one is a guess that cannot be trusted where the face is (measured: BlazePose,
        // on a frame with the head and shoulders under the quilt, put the whole face in 18 mm, 12 cm below
        // the real nose): the keep-outs would guard the wrong place, so the robot does not grasp near the head.
        let extent = face.as_ref().map_or(0.0, FaceRegion::extent);
        if extent < self.min_face_m {
            ctx.log(&format!(
                "face not located: its keypoints span {:.0} mm, under min_face_m ({:.0} mm), too small to be a face; not grasping near it",
                extent * 1000.0,
                self.min_face_m * 1000.0
            ));
            return Ok(Status::Failure);
        }
        let keep_out = |x: f64, y: f64| {
            face.as_ref()
                .is_some_and(|f| f.distance(x, y) < self.keep_out_m)
        };
        let below = (n.x + feet.x * self.below_m, n.y + feet.y * self.below_m);
        let grasp =
            if quilt_within(quilt, camera, below, GRASP_REACH_M) && !keep_out(below.0, below.1) {
                below
            } else {
                nearest_quilt(
                    quilt,
                    depth,
                    camera,
                    [n.x, n.y],
                    [feet.x, feet.y],
                    self.below_m,
                    &keep_out,
                )
                .unwrap_or(below)
            };
        let release = (
            grasp.0 + feet.x * self.pull_m,
            grasp.1 + feet.y * self.pull_m,
        );
        ctx.output(
            "plan",
            Value::Plan(Plan {
                steps: vec![world_move(
                    Vector2::new(grasp.0, grasp.1),
                    Vector2::new(release.0, release.1),
                    self.lift_m,
                    0.2,
                )],
            }),
        )?;
        Ok(Status::Success)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::{camera, flat_depth, quilt};

    #[test]
    fn the_uncover_grasp_is_the_quilt_nearest_the_face_outside_the_keep_out_and_never_above_it() {
        let (camera, depth) = (camera(), flat_depth());
        let quilt = quilt(&[
            (-0.05, 0.28, 0.05, 0.33), // above the head: never pulled toward the feet from there
            (0.08, 0.10, 0.16, 0.20),  // beside the chest
        ]);
        let nose = [0.0, 0.25];
        let anywhere = |_: f64, _: f64| false;
        let (x, y) =
            nearest_quilt(&quilt, &depth, &camera, nose, [0.0, -1.0], 0.07, &anywhere).unwrap();
        let r = ((x - nose[0]).powi(2) + (y - nose[1]).powi(2)).sqrt();
        assert!((0.07..0.12).contains(&r), "({x:.3}, {y:.3}) at {r:.3} m");
        assert!(y <= nose[1] && x >= 0.079, "({x:.3}, {y:.3})");
        // Nothing within reach: the caller falls back to the spot below the face.
        let bare = crate::test_scene::quilt(&[]);
        assert!(
            nearest_quilt(&bare, &depth, &camera, nose, [0.0, -1.0], 0.07, &anywhere).is_none()
        );
        // A keypoint's keep-out (an ear guessed beside the chest) pushes the grasp past it.
        let ear = (0.10, 0.15);
        let near_ear = |x: f64, y: f64| ((x - ear.0).powi(2) + (y - ear.1).powi(2)).sqrt() < 0.06;
        let (x, y) =
            nearest_quilt(&quilt, &depth, &camera, nose, [0.0, -1.0], 0.07, &near_ear).unwrap();
        assert!(!near_ear(x, y), "({x:.3}, {y:.3})");
    }
}
