//! The `sim` backend: the simulated world behind tuck-api's `Backend`, so a tree runs on it exactly as on the
//! robot. Observations are rendered frames with ground truth attached; a manipulation is simulated in slices
//! as the executor polls it.

use crate::arm::{self, Reach, Request};
use crate::body::PARTS;
use crate::cloth::ClothParams;
use crate::manipulate::{Motion, PickPlace};
use crate::scenario;
use crate::truth;
use crate::world::{World, INSTANCE_QUILT};
use std::collections::BTreeMap;
use tuck_api::{
    Backend, BackendError, BackendOptions, DepthImage, Limb, Manipulation, Mask,
    Motion as MotionStatus, Observation, RgbImage, Target, Value,
};

/// The gripper closes within this distance of the requested grasp point, metres.
pub const GRASP_RADIUS_M: f32 = 0.03;
/// The simulated arm's limits: highest lift, fastest motion (see [`crate::arm`] for all of them).
pub const MAX_LIFT_M: f64 = arm::MAX_LIFT_M as f64;
pub const MAX_SPEED_MPS: f64 = arm::MAX_SPEED_MPS as f64;
/// Longest settling after a release, seconds (earlier once the quilt is at rest).
const SETTLE_S: f32 = 2.0;
/// Simulated seconds advanced per poll: short enough that a halt stops the arm promptly.
const SLICE_S: f32 = 0.25;

pub struct SimBackend {
    pub world: World,
    motion: Option<Motion>,
    failed: Option<String>,
    stamp_s: f64,
    pub actions: u32,
    /// Of `actions`, those begun while a limb lay on the quilt (ground truth): the resolution's; the rest
    /// are the spreading's.
    resolution_actions: u32,
    /// The limbs on the quilt when the episode began (ground truth, for the episode report).
    initial_limbs: Vec<Limb>,
    /// The score when the episode began and after each manipulation that ran to its end.
    score_history: Vec<f64>,
    /// Whether any observation (or the start) had the face covered: safe cover asks that none did.
    face_covered_any: bool,
}

/// How the backend carries out a manipulation once the particle is grasped: lowered to a third of the lift
/// before letting go, then settled (the oracle simulates its candidates the same way).
pub fn pick_place(particle: usize, release: [f32; 2], lift: f32, speed: f32) -> PickPlace {
    PickPlace {
        particle,
        release,
        lift_z: lift,
        release_z: lift / 3.0,
        speed,
        settle_s: SETTLE_S,
        rest_energy: Some(2e-5),
    }
}

/// A limb as reports name it: `right_leg`.
pub fn limb_name(limb: Limb) -> &'static str {
    match limb {
        Limb::LeftArm => "left_arm",
        Limb::RightArm => "right_arm",
        Limb::LeftLeg => "left_leg",
        Limb::RightLeg => "right_leg",
    }
}

fn limb_list(limbs: &[Limb]) -> Value {
    Value::List(
        limbs
            .iter()
            .map(|&l| Value::Text(limb_name(l).into()))
            .collect(),
    )
}

/// How far past the head's centre `quilt=over_face` drags the quilt's headmost point when the setting
/// names no distance: the face is covered, some face keypoints still show beside the fold.
const OVER_FACE_M: f32 = 0.08;

/// The distance of `quilt=over_face` or `quilt=over_face:METRES` (0.15 hides every face keypoint);
/// `rest` is what follows `over_face`.
fn over_face_distance(value: &str, rest: &str) -> Result<f32, BackendError> {
    if rest.is_empty() {
        return Ok(OVER_FACE_M);
    }
    match rest.strip_prefix(':').and_then(|m| m.parse::<f32>().ok()) {
        Some(m) if (0.0..=0.3).contains(&m) => Ok(m),
        _ => Err(BackendError::Rejected(format!(
            "quilt={value}: expected over_face or over_face:METRES with 0 ≤ METRES ≤ 0.3"
        ))),
    }
}

/// The start state for testing a face guard (`quilt=over_face[:METRES]`): the quilt's headmost point
/// dragged to `past_head_m` past the head's centre, so that the episode begins with the face covered
/// whatever a planner would do. Fails when the seed's quilt does not end on the face.
fn pull_over_face(world: &mut World, past_head_m: f32) -> Result<(), BackendError> {
    let head = world.part_centre(crate::body::Part::Head);
    let feet = world.feet_direction();
    let up = [-feet[0], -feet[1]];
    let headmost = (0..world.cloth.pos.len())
        .max_by(|&a, &b| {
            let along = |k: usize| world.cloth.pos[k][0] * up[0] + world.cloth.pos[k][1] * up[1];
            along(a).total_cmp(&along(b))
        })
        .ok_or_else(|| {
            BackendError::Rejected("quilt=over_face: the quilt has no particles".into())
        })?;
    let release = [head[0] + up[0] * past_head_m, head[1] + up[1] * past_head_m];
    world.run(pick_place(headmost, release, 0.15, 0.3));
    if !world.coverage().face_covered {
        return Err(BackendError::Rejected(
            "quilt=over_face: the pull did not cover this seed's face".into(),
        ));
    }
    Ok(())
}

const CAMERA_SETTINGS: &str = "camera_width_px=N, camera_height_px=N, camera_hfov_deg=D, camera_vfov_deg=D, camera_x_m=X, camera_y_m=Y, camera_z_m=Z, camera_jitter_m=M, camera_jitter_deg=D";

/// Applies one `camera_*` setting; `None` when `key` is not one.
fn camera_setting(
    c: &mut crate::render::CameraSettings,
    key: &str,
    value: &str,
) -> Result<Option<()>, BackendError> {
    let number = |lo: f64, hi: f64| {
        value
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && (lo..=hi).contains(v))
            .ok_or_else(|| {
                BackendError::Rejected(format!(
                    "sim setting {key}={value}: a number in {lo}..={hi}"
                ))
            })
    };
    match key {
        "camera_width_px" => c.width = number(16.0, 4096.0)? as u32,
        "camera_height_px" => c.height = number(16.0, 4096.0)? as u32,
        "camera_hfov_deg" => c.hfov_deg = number(10.0, 150.0)?,
        "camera_vfov_deg" => c.vfov_deg = number(10.0, 150.0)?,
        "camera_x_m" => c.position[0] = number(-1.0, 1.0)?,
        "camera_y_m" => c.position[1] = number(-1.0, 1.0)?,
        "camera_z_m" => c.position[2] = number(0.3, 3.0)?,
        "camera_jitter_m" => c.jitter_m = number(0.0, 0.2)?,
        "camera_jitter_deg" => c.jitter_deg = number(0.0, 10.0)?,
        _ => return Ok(None),
    }
    Ok(Some(()))
}

impl SimBackend {
    pub fn new(options: &BackendOptions) -> Result<SimBackend, BackendError> {
        let name = options.scenario.as_deref().unwrap_or("none");
        let s = scenario::load(name).map_err(BackendError::Rejected)?;
        let mut world = World::from_scenario(&s, options.seed, ClothParams::default())
            .map_err(BackendError::Rejected)?;
        // The camera as mounted on this robot: intrinsics and pose are settings (default: a D435 colour
        // camera, see `CameraSettings`).
        let mut camera = crate::render::CameraSettings::default();
        let mut camera_set = false;
        for (key, value) in &options.settings {
            if let Some(()) = camera_setting(&mut camera, key, value)? {
                camera_set = true;
                continue;
            }
            match (key.as_str(), value.as_str()) {
                // The spreading experiments start with every interference already resolved: the limbs
                // stop holding the quilt, which then settles as it lies.
                ("interferences", "resolved") => {
                    world.resting.clear();
                    world.settle(1.0);
                }
                ("interferences", "as_set_up") => {}
                ("quilt", v) if v.starts_with("over_face") => {
                    let past_head_m = over_face_distance(v, &v["over_face".len()..])?;
                    pull_over_face(&mut world, past_head_m)?
                }
                _ => {
                    return Err(BackendError::Rejected(format!(
                        "unknown sim setting {key}={value}; known: interferences=resolved|as_set_up, quilt=over_face[:METRES], {CAMERA_SETTINGS}"
                    )))
                }
            }
        }
        if camera_set {
            world.camera = camera.for_seed(options.seed);
        }
        let start = world.coverage();
        Ok(SimBackend {
            score_history: vec![f64::from(start.score)],
            face_covered_any: start.face_covered,
            resolution_actions: 0,
            initial_limbs: world.limbs_on_quilt(),
            world,
            motion: None,
            failed: None,
            stamp_s: 0.0,
            actions: 0,
        })
    }

    fn world_point(&self, t: &Target) -> (f32, f32) {
        match *t {
            Target::World { x, y, .. } => (x as f32, y as f32),
            Target::Grid { x, y } => {
                let (wx, wy) = self.world.workspace.grid_to_world(x, y);
                (wx as f32, wy as f32)
            }
        }
    }
}

fn mask_of(frame: &crate::render::Frame, keep: impl Fn(u8) -> bool) -> Mask {
    Mask {
        width: frame.width,
        height: frame.height,
        data: frame.instance.iter().map(|&i| u8::from(keep(i))).collect(),
    }
}

impl Backend for SimBackend {
    fn name(&self) -> &str {
        "sim"
    }

    fn observe(&mut self) -> Result<Observation, BackendError> {
        self.face_covered_any |= self.world.coverage().face_covered;
        let frame = self.world.render();
        let mut truth_map = BTreeMap::new();
        truth_map.insert(
            "keypoints".into(),
            Value::Keypoints(truth::keypoints(
                &self.world.body,
                &self.world.camera,
                &frame,
            )),
        );
        truth_map.insert("grid".into(), Value::Grid(self.world.grid()));
        truth_map.insert(
            "mask/quilt".into(),
            Value::Mask(mask_of(&frame, |i| i == INSTANCE_QUILT)),
        );
        truth_map.insert(
            "mask/infant".into(),
            Value::Mask(mask_of(&frame, |i| (2..2 + PARTS.len() as u8).contains(&i))),
        );
        for part in PARTS {
            let id = part.instance();
            truth_map.insert(
                format!("mask/{}", part.name()),
                Value::Mask(mask_of(&frame, |i| i == id)),
            );
        }
        for (limb, name) in [
            (Limb::LeftArm, "left_arm"),
            (Limb::RightArm, "right_arm"),
            (Limb::LeftLeg, "left_leg"),
            (Limb::RightLeg, "right_leg"),
        ] {
            let ids: Vec<u8> = PARTS
                .iter()
                .filter(|p| p.limb() == Some(limb))
                .map(|p| p.instance())
                .collect();
            truth_map.insert(
                format!("mask/{name}"),
                Value::Mask(mask_of(&frame, |i| ids.contains(&i))),
            );
        }
        let limbs: Vec<Value> = self
            .world
            .limbs_on_quilt()
            .iter()
            .map(|l| Value::Text(format!("{l:?}")))
            .collect();
        truth_map.insert("limbs_on_quilt".into(), Value::List(limbs));
        truth_map.insert(
            "quilt_under_parts".into(),
            Value::Map(
                self.world
                    .quilt_under_parts()
                    .into_iter()
                    .map(|(part, n)| (part.name().to_string(), Value::Int(n as i64)))
                    .collect(),
            ),
        );
        for (k, v) in self.episode_report() {
            truth_map.insert(k, v);
        }
        Ok(Observation {
            rgb: RgbImage {
                width: frame.width,
                height: frame.height,
                data: frame.rgb,
            },
            depth: DepthImage {
                width: frame.width,
                height: frame.height,
                data: frame.depth,
            },
            camera: self.world.camera.clone(),
            workspace: self.world.workspace,
            stamp_s: self.stamp_s,
            ground_truth: truth_map,
        })
    }

    fn start(&mut self, m: &Manipulation) -> Result<(), BackendError> {
        if self.motion.is_some() {
            return Err(BackendError::Rejected(
                "a manipulation is already running".into(),
            ));
        }
        let (gx, gy) = self.world_point(&m.grasp);
        let (rx, ry) = self.world_point(&m.release);
        // `as f32` keeps a NaN a NaN and sends what overflows to ±∞, so the check sees every bad value.
        let request = Request {
            grasp: Some([gx, gy]),
            release: [rx, ry],
            lift_m: m.lift_m as f32,
            speed_mps: m.speed_mps as f32,
            settle_s: SETTLE_S,
        };
        arm::check(&request, &Reach::of_workspace(&self.world.workspace))
            .map_err(|e| BackendError::Rejected(format!("manipulation refused: {e}")))?;
        self.actions += 1;
        if !self.world.limbs_on_quilt().is_empty() {
            self.resolution_actions += 1;
        }
        let Some(particle) = self.world.grasp(gx, gy, GRASP_RADIUS_M) else {
            self.failed = Some(format!("failed grasp: no quilt within {GRASP_RADIUS_M} m of ({gx:.3}, {gy:.3}); the quilt is untouched"));
            return Ok(());
        };
        let plan = pick_place(particle, [rx, ry], m.lift_m as f32, m.speed_mps as f32);
        self.motion = Some(Motion::start(&mut self.world.cloth, plan));
        Ok(())
    }

    fn poll(&mut self) -> Result<MotionStatus, BackendError> {
        if let Some(reason) = self.failed.take() {
            return Ok(MotionStatus::Failed(reason));
        }
        let Some(mut motion) = self.motion.take() else {
            return Ok(MotionStatus::Idle);
        };
        let done = self.world.advance(&mut motion, SLICE_S);
        self.stamp_s += f64::from(SLICE_S);
        if done {
            self.score_history
                .push(f64::from(self.world.coverage().score));
            if motion.cut_short() {
                return Ok(MotionStatus::Failed(motion.cut_short_message()));
            }
            return Ok(MotionStatus::Done);
        }
        let progress = motion.progress();
        self.motion = Some(motion);
        Ok(MotionStatus::Moving { progress })
    }

    fn stop(&mut self) -> Result<(), BackendError> {
        if let Some(mut motion) = self.motion.take() {
            motion.release_now(&mut self.world.cloth);
            while !self.world.advance(&mut motion, SLICE_S) {}
        }
        Ok(())
    }

    fn forward_model(&mut self) -> Option<Box<dyn tuck_api::ForwardModel>> {
        Some(Box::new(crate::oracle::Oracle::new(self.world.clone())))
    }

    fn episode_report(&mut self) -> BTreeMap<String, Value> {
        let cov = self.world.coverage();
        let failed =
            crate::safe_cover::failed(&self.world, self.face_covered_any || cov.face_covered);
        let mut parts = BTreeMap::new();
        for (part, f) in &cov.parts {
            parts.insert(
                part.name().to_string(),
                Value::Float((f64::from(*f) * 1000.0).round() / 1000.0),
            );
        }
        BTreeMap::from([
            ("score".to_string(), Value::Float(f64::from(cov.score))),
            ("face_covered".to_string(), Value::Bool(cov.face_covered)),
            ("coverage".to_string(), Value::Map(parts)),
            ("actions".to_string(), Value::Int(i64::from(self.actions))),
            (
                "resolution_actions".to_string(),
                Value::Int(i64::from(self.resolution_actions)),
            ),
            (
                "spreading_actions".to_string(),
                Value::Int(i64::from(self.actions - self.resolution_actions)),
            ),
            (
                "score_history".to_string(),
                Value::List(
                    self.score_history
                        .iter()
                        .map(|&v| Value::Float(v))
                        .collect(),
                ),
            ),
            (
                "interferences_initial".to_string(),
                limb_list(&self.initial_limbs),
            ),
            (
                "interferences_final".to_string(),
                limb_list(&self.world.limbs_on_quilt()),
            ),
            ("safe_cover".to_string(), Value::Bool(failed.is_empty())),
            (
                "safe_cover_failed".to_string(),
                Value::List(failed.into_iter().map(Value::Text).collect()),
            ),
            (
                "face_covered_any_step".to_string(),
                Value::Bool(self.face_covered_any),
            ),
        ])
    }
}

/// Registers the `sim` backend.
pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.backend(
        "sim",
        "the in-process simulator: quilt, infant, RGB-D camera (--scenario NAME --seed N)",
        SimBackend::new,
    )
}
