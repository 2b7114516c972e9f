//! `TuckUp`: the last adjustment a carer makes, the quilt's top edge drawn up to the shoulders. The paper
//! notes that its randomly collected transitions never hold this fine phase, and the EM*D predictions are
//! least reliable there; a pull from the edge itself needs no model.

use crate::primitives::{feet_direction, guessed, world_move, Scene, View};
use crate::safety::{drag_allowed, FaceRegion, QuiltFootprint};
use crate::uncover_face::quilt_within;
use nalgebra::Vector2;
use tuck_api::{
    Camera, Context, Manifest, Mask, Node, NodeResult, NodeType, Params, Plan, Status, Ty, Value,
};

pub struct TuckUp {
    below_shoulders_m: f64,
    min_gap_m: f64,
    grip_m: f64,
    lift_m: f64,
    drag_keep_out_m: f64,
}

impl NodeType for TuckUp {
    fn manifest() -> Manifest {
        Scene::inputs(Manifest::action(
            "TuckUp",
            "when the quilt's top edge, in some lane up the body between (and just beyond) the shoulders, lies more than `min_gap_m` below the line `below_shoulders_m` under the shoulders, grasps it `grip_m` inside the edge and pulls it up to that line; Failure when the edge is there already or no quilt lies on the hips' line",
        ))
        .output("plan", Ty::Plan, "one manipulation")
        .param(
            "below_shoulders_m",
            0.02,
            "the edge is drawn up to this far below the shoulders' line (toward the feet), metres",
        )
        .range(-0.05, 0.2)
        .param(
            "min_gap_m",
            0.03,
            "an edge closer than this to its line is left as it is, metres",
        )
        .range(0.0, 0.3)
        .param("grip_m", 0.03, "the grasp lies this far inside the edge, metres")
        .range(0.0, 0.1)
        .param("lift_m", 0.05, "gripper altitude: low, so the quilt slides rather than folds")
        .range(0.02, 0.4)
        .param(
            "drag_keep_out_m",
            0.03,
            "the pull is shortened until the quilt dragged by it stays this far from the face (Execute's drag rule; keep the two equal)",
        )
        .range(0.0, 0.5)
    }
    fn create(p: &Params) -> Result<Self, tuck_api::NodeError> {
        Ok(TuckUp {
            below_shoulders_m: p.get("below_shoulders_m")?,
            min_gap_m: p.get("min_gap_m")?,
            grip_m: p.get("grip_m")?,
            lift_m: p.get("lift_m")?,
            drag_keep_out_m: p.get("drag_keep_out_m")?,
        })
    }
}

/// Whether the quilt mask holds the pixel under world spot `q` (at mattress height: the quilt is thin).
fn quilt_at(quilt: &Mask, camera: &Camera, q: Vector2<f64>) -> bool {
    quilt_within(quilt, camera, (q.x, q.y), 0.0)
}

/// The pull that brings the top edge up to its line, or why there is none.
pub fn tuck_up(
    view: &View,
    below_shoulders_m: f64,
    min_gap_m: f64,
    grip_m: f64,
    drag_keep_out_m: f64,
) -> Result<(Vector2<f64>, Vector2<f64>), String> {
    let feet = feet_direction(view, 0.5).map_err(|e| e.to_string())?;
    let world = |ks: &[usize]| -> Option<Vector2<f64>> {
        let pts: Vec<Vector2<f64>> = ks.iter().filter_map(|&k| guessed(view, k)).collect();
        (!pts.is_empty()).then(|| pts.iter().sum::<Vector2<f64>>() / pts.len() as f64)
    };
    let (Some(left), Some(right)) = (world(&[5]), world(&[6])) else {
        return Err("no shoulders".into());
    };
    let hips = world(&[11, 12]).ok_or("no hips")?;
    // Lanes up the body from the hips' line to the shoulders' line, across the shoulders and a little
    // beyond (the upper arms lie beside them): the lane whose quilt stops farthest short is pulled.
    let mid = (left + right) / 2.0;
    let mut best: Option<(f64, Vector2<f64>)> = None;
    for k in 0..=6 {
        let at = -0.25 + 0.25 * f64::from(k);
        let top = left + (right - left) * at + feet * below_shoulders_m;
        let start = top + feet * (hips - mid).dot(&feet);
        if !quilt_at(view.quilt, view.camera, start) {
            continue;
        }
        let span = (start - top).dot(&feet);
        // Up the lane 5 mm at a time; gaps up to 1 cm (the quilt's pattern, a fold's shadow) do not end
        // the quilt.
        let (mut edge, mut gap, mut t) = (0.0f64, 0.0f64, 0.0f64);
        while t <= span + 0.05 {
            if quilt_at(view.quilt, view.camera, start - feet * t) {
                edge = t;
                gap = 0.0;
            } else {
                gap += 0.005;
                if gap > 0.01 {
                    break;
                }
            }
            t += 0.005;
        }
        let short = span - edge;
        if best.is_none_or(|b| short > b.0) {
            best = Some((short, start - feet * (edge - grip_m).max(0.0)));
        }
    }
    let Some((short, grasp)) = best else {
        return Err("no quilt on the hips' line".into());
    };
    if short < min_gap_m {
        return Err(format!(
            "the top edge is within {:.0} mm of its line",
            short.max(0.0) * 1000.0
        ));
    }
    // Execute's drag rule: the quilt dragged by the pull stays `drag_keep_out_m` (and 5 mm more, against
    // rounding) from the face. Pulled less far when it would not, and not at all when less
    // than `min_gap_m` remains.
    let face = FaceRegion::from_keypoints(
        view.keypoints,
        view.depth,
        view.camera,
        crate::safety::FACE_MIN_SCORE as f32,
    )
    .ok_or("no face keypoint seen")?;
    let footprint = QuiltFootprint::from_mask(view.quilt, view.depth, view.camera, 6);
    let clear = |d: f64| {
        let shift = -feet * d;
        drag_allowed(&footprint, &face, shift.x, shift.y, drag_keep_out_m + 0.005)
    };
    let mut pull = short;
    while pull >= min_gap_m && !clear(pull) {
        pull -= 0.005;
    }
    if pull < min_gap_m {
        return Err(format!(
            "the quilt already lies near the face: a pull of {:.0} mm would bring it within {:.0} mm",
            min_gap_m * 1000.0,
            drag_keep_out_m * 1000.0
        ));
    }
    Ok((grasp, grasp - feet * pull))
}

impl Node for TuckUp {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let scene = Scene::read(ctx)?;
        match tuck_up(
            &scene.view(),
            self.below_shoulders_m,
            self.min_gap_m,
            self.grip_m,
            self.drag_keep_out_m,
        ) {
            Ok((grasp, release)) => {
                ctx.log(&format!(
                    "tuck up: the top edge drawn {:.0} mm toward the shoulders",
                    (release - grasp).norm() * 1000.0
                ));
                ctx.output(
                    "plan",
                    Value::Plan(Plan {
                        steps: vec![world_move(grasp, release, self.lift_m, 0.2)],
                    }),
                )?;
                Ok(Status::Success)
            }
            Err(why) => {
                ctx.log(&format!("no tuck up: {why}"));
                Ok(Status::Failure)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::{quilt, with_view};

    fn plan(quilt_mask: &Mask) -> Result<(Vector2<f64>, Vector2<f64>), String> {
        with_view(quilt_mask, |view| tuck_up(view, 0.02, 0.03, 0.03, 0.03))
    }

    #[test]
    fn a_top_edge_below_the_chest_is_drawn_up_to_the_shoulders() {
        let (grasp, release) = plan(&quilt(&[(-0.2, -0.3, 0.2, 0.02)])).unwrap();
        assert!((grasp.y - (0.02 - 0.03)).abs() < 0.01, "grasp {grasp:?}");
        // Up to 2 cm below the shoulders' line (y 0.13), straight toward the head.
        assert!(
            (release.y - (0.13 - 0.03)).abs() < 0.01,
            "release {release:?}"
        );
        assert!((release.x - grasp.x).abs() < 1e-9);
    }

    #[test]
    fn the_lane_left_shortest_is_pulled_and_an_edge_at_its_line_is_left_alone() {
        // Up to the line on the right half, 8 cm short of it left of the middle.
        let uneven = quilt(&[(-0.2, -0.3, -0.01, 0.05), (-0.01, -0.3, 0.2, 0.13)]);
        let (grasp, release) = plan(&uneven).unwrap();
        assert!(grasp.x < 0.0, "grasp {grasp:?}");
        assert!(release.y - grasp.y > 0.06, "{grasp:?} → {release:?}");
        let even = quilt(&[(-0.2, -0.3, 0.2, 0.12)]);
        assert!(plan(&even).unwrap_err().contains("within"));
    }

    #[test]
    fn the_pull_is_shortened_so_the_quilt_dragged_by_it_keeps_off_the_face() {
        // A fold of the quilt lies below and beside the nose: the full 11 cm pull would carry it onto
        // the face.
        let (grasp, release) =
            plan(&quilt(&[(-0.2, -0.3, 0.2, 0.02), (0.03, 0.17, 0.06, 0.2)])).unwrap();
        let pull = release.y - grasp.y;
        assert!(pull < 0.06, "pull {pull:.3}");
        // Right beside the face: nothing may be pulled toward it at all.
        let e = plan(&quilt(&[(-0.2, -0.3, 0.2, 0.02), (0.02, 0.22, 0.06, 0.26)])).unwrap_err();
        assert!(e.contains("near the face"), "{e}");
    }
}
