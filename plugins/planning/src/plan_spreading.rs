//! `PlanSpreading`: from the perception outputs to a spreading plan through the planner the tree names.

use crate::desired::{desired_grid, BodyAxis};
use crate::pruning::{cells_near, grasp_allowed, release_weight};
use crate::search::keep_out_cells;
use std::collections::BTreeMap;
use std::time::Instant;
use tuck_api::{
    Camera, Context, DepthImage, Grid, Keypoints, Manifest, Manipulation, Mask, Node, NodeError,
    NodeResult, NodeType, Params, Plan, Refers, SpreadingProblem, Status, Target, Ty, Value,
    Workspace, GRID_LEVELS,
};
use tuck_scene::geometry::{grid_from_depth, pixel_to_world};
use tuck_scene::safety::{depth_at, FaceRegion};

pub struct PlanSpreading {
    planner: String,
    model: String,
    steps: usize,
    seed: u64,
    lift_m: f64,
    speed_mps: f64,
    quilt_length_m: f64,
    quilt_width_m: f64,
    neck_gap_m: f64,
    face_keep_out_m: f64,
    release_keep_out_m: f64,
    cover_body: bool,
    stop_at: f64,
    options: BTreeMap<String, Value>,
    runs: u64,
}

impl NodeType for PlanSpreading {
    fn manifest() -> Manifest {
        Manifest::action(
            "PlanSpreading",
            "a spreading plan from the quilt's grid toward the quilt flat over the body, by the named planner and forward model",
        )
        .input("grid", Ty::Grid, "the quilt now (QuiltGrid)")
        .input("keypoints", Ty::Keypoints, "the infant's keypoints")
        .input("depth", Ty::Depth, "depth image")
        .input("camera", Ty::Camera, "the camera")
        .input("workspace", Ty::Workspace, "the bed")
        .input("infant_mask", Ty::Mask, "the infant")
        .optional_input(
            "quilt_mask",
            Ty::Mask,
            "the quilt: the model-free face rule drags all of it, also what lies off the grid",
        )
        .output("plan", Ty::Plan, "the actions, grid coordinates")
        .output("desired", Ty::Grid, "the goal grid")
        .output("predicted", Ty::Grid, "the model's prediction after the plan")
        .output("loss", Ty::Float, "the plan's objective (coverage: the score missed, plus half of eq. 5; mse: eq. 5)")
        .output("plan_s", Ty::Float, "seconds spent planning")
        .output(
            "score_seen",
            Ty::Float,
            "coverage objective: the cover score the quilt as it lies gives the body parts seen (0..100)",
        )
        .param("planner", "ga", "planner: ga, pso, cem, gradient, random, oracle, or a plugin's")
        .refers(Refers::Planner)
        .param(
            "objective",
            "coverage",
            "coverage: the score the predicted quilt gives the body parts seen (eq. 5 breaks ties); mse: eq. 5 alone, the paper's",
        )
        .choices(&["coverage", "mse"])
        .param("model", "emd.depth", "forward model (`backend`: the backend's own; the oracle uses it always)")
        .refers(Refers::ForwardModel)
        .param("steps", 1, "actions per plan, chained through the model")
        .range(1.0, 3.0)
        .param("seed", 0, "the planner's random seed (each call adds its count)")
        .param("population", 0, "ga/pso/cem/random: candidates per round (0: the planner's default)")
        .range(0.0, 4096.0)
        .param("iterations", 0, "ga: generations; pso, cem, gradient: iterations (0: the planner's default)")
        .range(0.0, 1000.0)
        .param("mutation", 0.3, "ga: probability a gene mutates")
        .range(0.0, 1.0)
        .param("crossover", 0.7, "ga: probability two parents cross over")
        .range(0.0, 1.0)
        .param("options", Value::Map(BTreeMap::new()), "further planner settings by name")
        .param("lift_m", 0.15, "gripper altitude while moving")
        .range(0.02, 0.4)
        .param("speed_mps", 0.3, "gripper speed")
        .range(0.05, 1.0)
        .param("quilt_length_m", 0.7, "the quilt's side along the body")
        .range(0.1, 2.0)
        .param("quilt_width_m", 0.7, "the quilt's side across the body")
        .range(0.1, 2.0)
        .param(
            "neck_gap_m",
            0.02,
            "the goal's top edge this far below the shoulder line",
        )
        .range(-0.2, 0.3)
        .param(
            "face_keep_out_m",
            0.06,
            "a predicted quilt within this of the face keypoints covers the face: the plan is rejected; no grasp there either, and the quilt dragged by the plan keeps this far (Execute's own keep-outs must not be wider)",
        )
        .range(0.0, 0.5)
        .param(
            "release_keep_out_m",
            0.10,
            "no release within this of the face keypoints (Execute's must not be wider)",
        )
        .range(0.0, 0.5)
        .param(
            "stop_at",
            0.0,
            "coverage objective: Failure without planning (done spreading) once the cover score seen reaches this (0: never)",
        )
        .range(0.0, 100.0)
    }

    fn create(p: &Params) -> Result<Self, NodeError> {
        let mut options: BTreeMap<String, Value> = p.get("options")?;
        for key in ["population", "iterations"] {
            if let Some(v) = p.values.get(key).filter(|v| **v != Value::Int(0)) {
                options.entry(key.into()).or_insert_with(|| v.clone());
            }
        }
        for key in ["mutation", "crossover"] {
            if let Some(v) = p.values.get(key) {
                options.entry(key.into()).or_insert_with(|| v.clone());
            }
        }
        Ok(PlanSpreading {
            planner: p.get("planner")?,
            model: p.get("model")?,
            steps: p.get::<i64>("steps")? as usize,
            seed: p.get::<i64>("seed")? as u64,
            lift_m: p.get("lift_m")?,
            speed_mps: p.get("speed_mps")?,
            quilt_length_m: p.get("quilt_length_m")?,
            quilt_width_m: p.get("quilt_width_m")?,
            neck_gap_m: p.get("neck_gap_m")?,
            face_keep_out_m: p.get("face_keep_out_m")?,
            release_keep_out_m: p.get("release_keep_out_m")?,
            cover_body: p.get::<String>("objective")? == "coverage",
            stop_at: p.get("stop_at")?,
            options,
            runs: 0,
        })
    }
}

/// A keypoint lifted to grid coordinates through depth (a hole in the depth uses `fallback_depth`).
fn grid_point(
    kp: &Keypoints,
    k: usize,
    depth: &DepthImage,
    camera: &Camera,
    ws: &Workspace,
    fallback_depth: f64,
) -> Option<[f64; 2]> {
    let p = kp
        .points
        .get(k)
        .filter(|p| p.score > 0.0 && p.x.is_finite() && p.y.is_finite())?;
    let (u, v) = (f64::from(p.x), f64::from(p.y));
    let d = depth_at(depth, u, v).unwrap_or(fallback_depth);
    let w = pixel_to_world(camera, u, v, d);
    let (c, r) = ws.world_to_grid(w.x, w.y);
    (c.is_finite() && r.is_finite()).then_some([c, r])
}

fn median_depth(depth: &DepthImage) -> f64 {
    let mut v: Vec<f32> = depth
        .data
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d > 0.0)
        .step_by(97)
        .collect();
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).map_or(1.0, |&d| f64::from(d))
}

impl PlanSpreading {
    /// The forward model the planner runs with: the oracle plans with the simulator itself.
    fn model_used(&self) -> &str {
        if self.planner == "oracle" {
            "backend"
        } else {
            &self.model
        }
    }

    fn problem(&self, ctx: &mut dyn Context) -> Result<Option<SpreadingProblem>, NodeError> {
        let state: Grid = ctx.input("grid")?;
        let kp: Keypoints = ctx.input("keypoints")?;
        let depth: DepthImage = ctx.input("depth")?;
        let camera: Camera = ctx.input("camera")?;
        let ws: Workspace = ctx.input("workspace")?;
        let infant: Mask = ctx.input("infant_mask")?;
        if !state.is_well_formed() {
            return Err(NodeError::Data("the quilt grid is malformed".into()));
        }
        let cell = ws.cell();
        let fallback = median_depth(&depth);
        let at = |k| grid_point(&kp, k, &depth, &camera, &ws, fallback);
        let (Some(nose), Some(l), Some(r)) = (at(0), at(5), at(6)) else {
            ctx.log("no nose and shoulders: the body axis is unknown");
            return Ok(None);
        };
        let shoulders = [(l[0] + r[0]) / 2.0, (l[1] + r[1]) / 2.0];
        let line = [r[0] - l[0], r[1] - l[1]];
        let len = (line[0] * line[0] + line[1] * line[1]).sqrt();
        if len < 1e-6 {
            ctx.log("the shoulders coincide: the body axis is unknown");
            return Ok(None);
        }
        let mut feet = [-line[1] / len, line[0] / len];
        if feet[0] * (shoulders[0] - nose[0]) + feet[1] * (shoulders[1] - nose[1]) < 0.0 {
            feet = [-feet[0], -feet[1]];
        }
        let infant_levels = grid_from_depth(&depth, &infant, &camera, &ws)
            .map_err(NodeError::Data)?
            .levels;
        let desired = desired_grid(
            &BodyAxis { shoulders, feet },
            &infant_levels,
            &state.levels,
            -self.neck_gap_m / cell,
            self.quilt_length_m / cell,
            self.quilt_width_m / cell,
        );
        let Some(face) = FaceRegion::from_keypoints(
            &kp,
            &depth,
            &camera,
            tuck_scene::safety::FACE_MIN_SCORE as f32,
        ) else {
            ctx.log("no face keypoint seen: no plan is safe");
            return Ok(None);
        };
        let face_grid: Vec<[f64; 2]> = face
            .points
            .iter()
            .map(|p| {
                let (c, r) = ws.world_to_grid(p[0], p[1]);
                [c, r]
            })
            .collect();
        let face_cells = cells_near(&face_grid, self.face_keep_out_m / cell);
        let release_keep_out = cells_near(&face_grid, self.release_keep_out_m / cell);
        let seed = self.seed.wrapping_add(self.runs);
        let quilt_mask: Option<Mask> = ctx.optional_input("quilt_mask")?;
        let quilt_points = quilt_mask
            .map(|m| {
                tuck_scene::safety::QuiltFootprint::from_mask(&m, &depth, &camera, 6)
                    .points
                    .iter()
                    .map(|p| {
                        let (c, r) = ws.world_to_grid(p[0], p[1]);
                        [c as f32, r as f32]
                    })
                    .collect()
            })
            .unwrap_or_default();
        let cover = if self.cover_body {
            crate::cover::cover_parts(at, cell, &desired, &face_cells)
        } else {
            Vec::new()
        };
        Ok(Some(SpreadingProblem {
            cover,
            grasp_allowed: grasp_allowed(&state, &face_cells),
            release_weight: release_weight(&state, &desired, &release_keep_out, 3.0, 0.25),
            state,
            desired,
            steps: self.steps,
            face_cells,
            face_max_level: 0.5,
            quilt_points,
            face_points: face_grid
                .iter()
                .map(|p| [p[0] as f32, p[1] as f32])
                .collect(),
            grasp_keep_out: keep_out_cells(self.face_keep_out_m, &ws),
            release_keep_out: keep_out_cells(self.release_keep_out_m, &ws),
            drag_keep_out: keep_out_cells(self.face_keep_out_m, &ws),
            seed,
            options: self.options.clone(),
        }))
    }
}

fn to_grid(levels: &[f32]) -> Grid {
    Grid {
        levels: levels
            .iter()
            .map(|&l| l.round().clamp(0.0, f32::from(GRID_LEVELS - 1)) as u8)
            .collect(),
    }
}

impl Node for PlanSpreading {
    fn uses(&self) -> Vec<(Refers, String)> {
        vec![
            (Refers::Planner, self.planner.clone()),
            (Refers::ForwardModel, self.model_used().to_string()),
        ]
    }

    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        self.runs += 1;
        let Some(problem) = self.problem(ctx)? else {
            return Ok(Status::Failure);
        };
        let levels: Vec<f32> = problem.state.levels.iter().map(|&l| f32::from(l)).collect();
        // The coverage objective's score of the quilt as it lies; `None` under eq. 5 alone.
        let seen = (!problem.cover.is_empty())
            .then(|| crate::cover::predicted_score(&levels, &problem.cover));
        if let Some(seen) = seen {
            ctx.output("score_seen", Value::Float(f64::from(seen)))?;
            // Every action risks a good state (a fold, a guard's pull): a user's "good enough" ends here.
            if self.stop_at > 0.0 && f64::from(seen) >= self.stop_at {
                ctx.log(&format!(
                    "cover score seen {seen:.1} reaches stop_at {:.1}: done spreading",
                    self.stop_at
                ));
                return Ok(Status::Failure);
            }
        }
        let start = Instant::now();
        // A model or planner error is a broken installation or a bug, never what the world did: it stays an
        // error (a fault), so no ForceSuccess above can turn it into "done spreading".
        let plan = ctx.plan_spreading(&self.planner, self.model_used(), &problem)?;
        let plan_s = start.elapsed().as_secs_f64();
        // A planner from a plugin is not trusted with the rules: its plan is checked again here.
        if let Err(why) = crate::search::check_plan(&plan, &problem) {
            ctx.log(&format!("{}: plan refused: {why}", self.planner));
            return Ok(Status::Failure);
        }
        // Doing nothing is always a candidate: a plan predicted to end farther from the goal than the quilt
        // is now is not worth executing (the tree decides what next — usually: done spreading).
        let now = crate::search::objective(&levels, &problem);
        ctx.output("plan_s", Value::Float(plan_s))?;
        if plan.loss >= now {
            ctx.log(&format!(
                "{}: the best plan found (loss {:.3}) does not improve on the quilt as it lies (loss {now:.3})",
                self.planner, plan.loss
            ));
            return Ok(Status::Failure);
        }
        ctx.log(&format!(
            "{} planned {} step(s) in {plan_s:.3} s: loss {:.3} (now {now:.3}), {} predictions ({} face cells, {} grasp cells)",
            self.planner,
            plan.actions.len(),
            plan.loss,
            plan.evaluations,
            problem.face_cells.len(),
            problem.grasp_allowed.iter().filter(|&&a| a).count()
        ));
        if let Some(seen) = seen {
            let short = |grid: &[f32]| {
                crate::cover::uncovered(grid, &problem.cover)
                    .iter()
                    .map(|(name, share)| format!("{name} {:.0}%", 100.0 * share))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            ctx.log(&format!(
                "cover score seen {seen:.1}, predicted {:.1}; short now: [{}], predicted: [{}]",
                crate::cover::predicted_score(&plan.predicted, &problem.cover),
                short(&levels),
                short(&plan.predicted)
            ));
        }
        let steps = plan
            .actions
            .iter()
            .map(|a| Manipulation {
                grasp: Target::Grid {
                    x: f64::from(a[0]),
                    y: f64::from(a[1]),
                },
                release: Target::Grid {
                    x: f64::from(a[2]),
                    y: f64::from(a[3]),
                },
                lift_m: self.lift_m,
                speed_mps: self.speed_mps,
            })
            .collect();
        ctx.output("plan", Value::Plan(Plan { steps }))?;
        ctx.output("desired", Value::Grid(to_grid(&problem.desired)))?;
        ctx.output("predicted", Value::Grid(to_grid(&plan.predicted)))?;
        ctx.output("loss", Value::Float(f64::from(plan.loss)))?;
        Ok(Status::Success)
    }
}
