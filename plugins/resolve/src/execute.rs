use crate::safety::{self, FaceRegion, QuiltFootprint, SafetyEnvelope};
use tuck_api::{
    Camera, Context, DepthImage, Keypoints, Manifest, Manipulation, Motion, Node, NodeError,
    NodeResult, NodeType, Params, Plan, Status, Target, Ty, Workspace,
};

/// Executes a manipulation, or a plan step by step, on the backend: Running while the arm moves.
/// Halting it stops the arm. Before anything moves, every step must be well formed (finite numbers, a
/// positive lift, a speed in the arm's range): a step that is not is a defect of the planner or the tree,
/// an error naming the step. Every step then passes the safety envelope (bed, lift, face keep-out, and
/// with `quilt_mask` the drag rule over the plan's pulls so far), all before the first moves: a refused
/// step fails the node with the reason and nothing reaches the backend.
pub struct Execute {
    first_only: bool,
    safety: bool,
    limits: Limits,
    steps: Vec<Manipulation>,
    next: usize,
    /// The envelope and face of the current run of the node (`None` with `safety: false`).
    envelope: Option<(SafetyEnvelope, Option<FaceRegion>)>,
    /// Where the quilt lies, when `quilt_mask` is connected: drags are checked against it.
    quilt: Option<QuiltFootprint>,
}

#[derive(Clone, Copy)]
struct Limits {
    margin_m: f64,
    min_lift_m: f64,
    max_lift_m: f64,
    grasp_keep_out_m: f64,
    release_keep_out_m: f64,
    drag_keep_out_m: f64,
    face_min_score: f32,
    min_speed_mps: f64,
    max_speed_mps: f64,
}

impl Execute {
    pub const MANIPULATION: &'static str = "manipulation";
    pub const PLAN: &'static str = "plan";
    pub const FIRST_ONLY: &'static str = "first_only";
    pub const KEYPOINTS: &'static str = "keypoints";
    pub const DEPTH: &'static str = "depth";
    pub const CAMERA: &'static str = "camera";
    pub const WORKSPACE: &'static str = "workspace";
}

impl NodeType for Execute {
    fn manifest() -> Manifest {
        Manifest::action(
            "Execute",
            "runs a manipulation or a plan on the backend; Failure when a step fails",
        )
        .optional_input(
            Self::MANIPULATION,
            Ty::Manipulation,
            "one manipulation (connect this or `plan`)",
        )
        .optional_input(
            Self::PLAN,
            Ty::Plan,
            "a sequence of manipulations (connect this or `manipulation`)",
        )
        .optional_input(
            Self::KEYPOINTS,
            Ty::Keypoints,
            "the infant's keypoints: the face keep-out is around the head keypoints",
        )
        .optional_input(Self::DEPTH, Ty::Depth, "depth image, to place the face in the world")
        .optional_input(Self::CAMERA, Ty::Camera, "the camera the keypoints were seen with")
        .optional_input(Self::WORKSPACE, Ty::Workspace, "the bed workspace")
        .optional_input(
            "quilt_mask",
            Ty::Mask,
            "the quilt: when connected, no step may drag it near the face (each part moved by any share of each pull so far)",
        )
        .param(
            Self::FIRST_ONLY,
            false,
            "execute only the plan's first step (then re-plan)",
        )
        .param(
            "safety",
            true,
            "check every step against the envelope (needs keypoints, depth, camera, workspace); false only without an infant",
        )
        .param("grasp_keep_out_m", 0.05, "no grasp nearer the face than this")
        .range(0.0, 0.5)
        .param(
            "release_keep_out_m",
            0.10,
            "no release nearer the face than this",
        )
        .range(0.0, 0.5)
        .param("min_lift_m", 0.02, "lowest lift allowed")
        .range(0.0, 1.0)
        .param("max_lift_m", 0.4, "highest lift allowed")
        .range(0.0, 1.0)
        .param(
            "drag_keep_out_m",
            safety::DRAG_KEEP_OUT_M,
            "with quilt_mask: the quilt moved by a step's displacement stays this far from the face all the way",
        )
        .range(0.0, 0.5)
        .param(
            "margin_m",
            0.0,
            "grasp and release this far inside the workspace's edge",
        )
        .range(0.0, 0.5)
        .param(
            "min_speed_mps",
            0.05,
            "slowest gripper speed a step may ask for (a slower one is an error: a crawl keeps the arm busy for ever)",
        )
        .range(0.001, 10.0)
        .param(
            "max_speed_mps",
            1.5,
            "fastest gripper speed a step may ask for (a faster one is an error)",
        )
        .range(0.001, 10.0)
        .param(
            "face_min_score",
            safety::FACE_MIN_SCORE,
            "face keypoints scored at least this place the face; lower it to keep the keep-outs around a pose model's guesses where the quilt hides the face (guard_face does: otherwise a covered face refuses the very pull that uncovers it)",
        )
        .range(0.0, 1.0)
    }

    fn create(params: &Params) -> Result<Self, NodeError> {
        Ok(Execute {
            first_only: params.get(Self::FIRST_ONLY)?,
            safety: params.get("safety")?,
            limits: Limits {
                margin_m: params.get("margin_m")?,
                min_lift_m: params.get("min_lift_m")?,
                max_lift_m: params.get("max_lift_m")?,
                grasp_keep_out_m: params.get("grasp_keep_out_m")?,
                release_keep_out_m: params.get("release_keep_out_m")?,
                drag_keep_out_m: params.get("drag_keep_out_m")?,
                face_min_score: params.get::<f64>("face_min_score")? as f32,
                min_speed_mps: params.get("min_speed_mps")?,
                max_speed_mps: params.get("max_speed_mps")?,
            },
            steps: Vec::new(),
            next: 0,
            envelope: None,
            quilt: None,
        })
    }
}

impl Execute {
    /// The envelope for this run of the node, from its inputs; a face that cannot be placed is `None`,
    /// which refuses every step.
    fn envelope_from(
        &mut self,
        ctx: &mut dyn Context,
    ) -> Result<(SafetyEnvelope, Option<FaceRegion>), NodeError> {
        let workspace: Option<Workspace> = ctx.optional_input(Self::WORKSPACE)?;
        let keypoints: Option<Keypoints> = ctx.optional_input(Self::KEYPOINTS)?;
        let depth: Option<DepthImage> = ctx.optional_input(Self::DEPTH)?;
        let camera: Option<Camera> = ctx.optional_input(Self::CAMERA)?;
        let (Some(workspace), Some(keypoints), Some(depth), Some(camera)) =
            (workspace, keypoints, depth, camera)
        else {
            return Err(NodeError::Port(
                "the safety envelope needs `workspace`, `keypoints`, `depth` and `camera` connected and set (or `safety: false` where there is no infant)".into(),
            ));
        };
        let l = self.limits;
        let envelope = SafetyEnvelope {
            workspace,
            margin_m: l.margin_m,
            min_lift_m: l.min_lift_m,
            max_lift_m: l.max_lift_m,
            grasp_keep_out_m: l.grasp_keep_out_m,
            release_keep_out_m: l.release_keep_out_m,
        };
        // Never zero: a keypoint the model does not place at all (score 0) says nothing of the face.
        let face = FaceRegion::from_keypoints(
            &keypoints,
            &depth,
            &camera,
            l.face_min_score.max(f32::MIN_POSITIVE),
        );
        let quilt: Option<tuck_api::Mask> = ctx.optional_input("quilt_mask")?;
        self.quilt = quilt.map(|m| QuiltFootprint::from_mask(&m, &depth, &camera, 6));
        Ok((envelope, face))
    }

    /// Every step against the envelope before the first moves: a plan that would be refused halfway is
    /// not begun. The drag rule judges each step with the plan's earlier pulls (the quilt they may have
    /// moved), as the planners do.
    fn refusal(&self) -> Option<String> {
        let (envelope, face) = self.envelope.as_ref()?;
        let n = self.steps.len();
        for (k, step) in self.steps.iter().enumerate() {
            if let Err(violation) = safety::check(envelope, step, face.as_ref()) {
                return Some(format!("step {} of {n}: {violation}", k + 1));
            }
        }
        if let (Some(quilt), Some(face)) = (&self.quilt, face) {
            let drag = safety::check_plan_drag(
                envelope,
                &self.steps,
                quilt,
                face,
                self.limits.drag_keep_out_m,
            );
            if let Err((k, violation)) = drag {
                return Some(format!("step {} of {n}: {violation}", k + 1));
            }
        }
        None
    }

    fn start_next(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let Some(step) = self.steps.get(self.next).cloned() else {
            return Ok(Status::Success);
        };
        ctx.log(&format!("step {} of {}", self.next + 1, self.steps.len()));
        ctx.backend()?.start(&step)?;
        self.next += 1;
        Ok(Status::Running)
    }
}

/// What no backend can carry out whatever the world looks like: a non-finite number, a lift that is not
/// positive, a speed outside `[min_speed_mps, max_speed_mps]`.
fn well_formed(m: &Manipulation, l: &Limits) -> Result<(), String> {
    let coordinates = |t: &Target| match *t {
        Target::World { x, y, z } => vec![x, y, z],
        Target::Grid { x, y } => vec![x, y],
    };
    for (which, target) in [("grasp", &m.grasp), ("release", &m.release)] {
        if !coordinates(target).iter().all(|c| c.is_finite()) {
            return Err(format!(
                "the {which} {target:?} has a non-finite coordinate"
            ));
        }
    }
    if !(m.lift_m.is_finite() && m.lift_m > 0.0) {
        return Err(format!("lift {} m is not a positive number", m.lift_m));
    }
    if !(m.speed_mps.is_finite() && (l.min_speed_mps..=l.max_speed_mps).contains(&m.speed_mps)) {
        return Err(format!(
            "speed {} m/s is outside [{}, {}] m/s (min_speed_mps, max_speed_mps)",
            m.speed_mps, l.min_speed_mps, l.max_speed_mps
        ));
    }
    Ok(())
}

impl Node for Execute {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let single: Option<Manipulation> = ctx.optional_input(Self::MANIPULATION)?;
        let plan: Option<Plan> = ctx.optional_input(Self::PLAN)?;
        self.steps = match (single, plan) {
            (Some(m), None) => vec![m],
            (None, Some(p)) => p.steps,
            (Some(_), Some(_)) => {
                return Err(NodeError::Port(
                    "connect `manipulation` or `plan`, not both".into(),
                ))
            }
            (None, None) => {
                return Err(NodeError::Port(
                    "nothing to execute: `manipulation` and `plan` have no value".into(),
                ))
            }
        };
        if self.first_only {
            self.steps.truncate(1);
        }
        let count = self.steps.len();
        for (k, step) in self.steps.iter().enumerate() {
            well_formed(step, &self.limits).map_err(|why| {
                NodeError::Data(format!(
                    "step {} of {count} is malformed, nothing was executed (a defect of the planner or the tree that made it): {why}",
                    k + 1
                ))
            })?;
        }
        self.envelope = if self.safety {
            Some(self.envelope_from(ctx)?)
        } else {
            None
        };
        self.next = 0;
        if let Some(why) = self.refusal() {
            ctx.log(&format!(
                "refused by the safety envelope, nothing was executed: {why}"
            ));
            return Ok(Status::Failure);
        }
        self.start_next(ctx)
    }

    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        match ctx.backend()?.poll()? {
            Motion::Moving { .. } => Ok(Status::Running),
            Motion::Done | Motion::Idle => self.start_next(ctx),
            Motion::Failed(reason) => {
                ctx.log(&format!("step {} failed: {reason}", self.next));
                Ok(Status::Failure)
            }
        }
    }

    fn on_halted(&mut self, ctx: &mut dyn Context) -> Result<(), NodeError> {
        ctx.backend()?.stop()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scene::bed;

    fn world(x: f64, y: f64) -> Target {
        Target::World { x, y, z: 0.0 }
    }

    fn pull(from: (f64, f64), to: (f64, f64)) -> Manipulation {
        Manipulation {
            grasp: world(from.0, from.1),
            release: world(to.0, to.1),
            lift_m: 0.1,
            speed_mps: 0.3,
        }
    }

    fn execute(steps: Vec<Manipulation>) -> Execute {
        let limits = Limits {
            margin_m: 0.0,
            min_lift_m: 0.02,
            max_lift_m: 0.4,
            grasp_keep_out_m: 0.05,
            release_keep_out_m: 0.1,
            drag_keep_out_m: 0.03,
            face_min_score: 0.3,
            min_speed_mps: 0.05,
            max_speed_mps: 1.5,
        };
        let envelope = SafetyEnvelope {
            workspace: bed(),
            margin_m: 0.0,
            min_lift_m: 0.02,
            max_lift_m: 0.4,
            grasp_keep_out_m: 0.05,
            release_keep_out_m: 0.1,
        };
        // The nose at y = 0.3; the quilt's top edge 20 cm below it.
        let face = FaceRegion {
            points: vec![[0.0, 0.3]],
        };
        let quilt = QuiltFootprint {
            points: (0..=20).map(|i| [0.0, 0.1 - 0.01 * f64::from(i)]).collect(),
        };
        Execute {
            first_only: false,
            safety: true,
            limits,
            steps,
            next: 0,
            envelope: Some((envelope, Some(face))),
            quilt: Some(quilt),
        }
    }

    #[test]
    fn a_plan_whose_later_step_breaks_the_drag_rule_is_refused_before_its_first_step_moves() {
        // 15 cm toward the feet, then 18 cm back toward the head: the sum (3 cm up) looks harmless, but a
        // part the first pull left where it was ends 2 cm from the nose.
        let plan = vec![
            pull((0.0, 0.0), (0.0, -0.15)),
            pull((0.0, -0.15), (0.0, 0.03)),
        ];
        let why = execute(plan.clone()).refusal().expect("refused");
        assert!(why.starts_with("step 2 of 2: the pull (0.000, 0.180) m, after the plan's first pull, would drag the quilt to 0.020 m"), "{why}");
        // Its first step alone is fine, and so is a second pull that keeps 3 cm.
        assert_eq!(execute(plan[..1].to_vec()).refusal(), None);
        let gentle = vec![plan[0].clone(), pull((0.0, -0.15), (0.0, -0.02))];
        assert_eq!(execute(gentle).refusal(), None);
        // A later step's grasp near the face is found before anything moves too.
        let near = vec![plan[0].clone(), pull((0.0, 0.27), (0.0, 0.0))];
        let why = execute(near).refusal().expect("refused");
        assert!(
            why.starts_with("step 2 of 2: grasp at (0.000, 0.270) m"),
            "{why}"
        );
    }
}
