//! Observe and Execute on the simulator, through the runtime, as a tree uses them.

use std::sync::atomic::AtomicBool;
use tuck_api::*;
use tuck_runtime::run::{run_episode, RunConfig, RunStatus};
use tuck_runtime::Registry;

/// Writes a grid-coordinate manipulation (the planner's job, once it exists).
struct Aim {
    m: Manipulation,
}

impl NodeType for Aim {
    fn manifest() -> Manifest {
        Manifest::action("Aim", "test fixture: a manipulation in grid cells")
            .param(
                "g",
                vec![Value::Float(32.0), Value::Float(50.0)],
                "grasp cell",
            )
            .param(
                "r",
                vec![Value::Float(32.0), Value::Float(30.0)],
                "release cell",
            )
            .output("manipulation", Ty::Manipulation, "")
    }
    fn create(p: &Params) -> Result<Self, NodeError> {
        let cell = |name: &str| -> Result<(f64, f64), NodeError> {
            let v: Vec<Value> = p.get(name)?;
            match v.as_slice() {
                [a, b] => Ok((
                    f64::from_value(a.clone()).unwrap_or(0.0),
                    f64::from_value(b.clone()).unwrap_or(0.0),
                )),
                _ => Err(NodeError::Param(format!("{name} needs two numbers"))),
            }
        };
        let (g, r) = (cell("g")?, cell("r")?);
        Ok(Aim {
            m: Manipulation {
                grasp: Target::Grid { x: g.0, y: g.1 },
                release: Target::Grid { x: r.0, y: r.1 },
                lift_m: 0.15,
                speed_mps: 0.4,
            },
        })
    }
}

impl Node for Aim {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.output("manipulation", self.m.clone())?;
        Ok(Status::Success)
    }
}

/// Writes a manipulation that grasps the quilt below the chin and releases it on the nose — what a
/// careless planner might do.
struct AimAtFace;

impl NodeType for AimAtFace {
    fn manifest() -> Manifest {
        Manifest::action("AimAtFace", "test fixture: a release on the nose")
            .input("keypoints", Ty::Keypoints, "")
            .input("depth", Ty::Depth, "")
            .input("camera", Ty::Camera, "")
            .output("manipulation", Ty::Manipulation, "")
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(AimAtFace)
    }
}

impl Node for AimAtFace {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let kp: Keypoints = ctx.input("keypoints")?;
        let depth: DepthImage = ctx.input("depth")?;
        let camera: Camera = ctx.input("camera")?;
        let nose = kp.points[0];
        let d =
            tuck_resolve::safety::depth_at(&depth, f64::from(nose.x), f64::from(nose.y)).unwrap();
        let w = tuck_resolve::geometry::pixel_to_world(
            &camera,
            f64::from(nose.x),
            f64::from(nose.y),
            d,
        );
        ctx.output(
            "manipulation",
            Manipulation {
                grasp: Target::World {
                    x: w.x,
                    y: w.y - 0.25,
                    z: 0.0,
                },
                release: Target::World {
                    x: w.x,
                    y: w.y,
                    z: 0.0,
                },
                lift_m: 0.15,
                speed_mps: 0.4,
            },
        )?;
        Ok(Status::Success)
    }
}

/// Writes a manipulation no arm can carry out — what a broken planner might hand Execute.
struct AimMalformed {
    m: Manipulation,
}

impl NodeType for AimMalformed {
    fn manifest() -> Manifest {
        Manifest::action("AimMalformed", "test fixture: a malformed manipulation")
            .param(
                "case",
                "nan_release",
                "nan_release | infinite_grasp | crawl | too_fast | zero_lift",
            )
            .output("manipulation", Ty::Manipulation, "")
    }
    fn create(p: &Params) -> Result<Self, NodeError> {
        let mut m = Manipulation {
            grasp: Target::Grid { x: 32.0, y: 50.0 },
            release: Target::Grid { x: 32.0, y: 30.0 },
            lift_m: 0.15,
            speed_mps: 0.4,
        };
        match p.get::<String>("case")?.as_str() {
            "nan_release" => {
                m.release = Target::Grid {
                    x: f64::NAN,
                    y: f64::NAN,
                }
            }
            "infinite_grasp" => {
                m.grasp = Target::World {
                    x: f64::INFINITY,
                    y: 0.0,
                    z: 0.0,
                }
            }
            "crawl" => m.speed_mps = 1e-9,
            "too_fast" => m.speed_mps = 1e9,
            "zero_lift" => m.lift_m = 0.0,
            other => return Err(NodeError::Param(format!("no case {other}"))),
        }
        Ok(AimMalformed { m })
    }
}

impl Node for AimMalformed {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.output("manipulation", self.m.clone())?;
        Ok(Status::Success)
    }
}

fn registry() -> Registry {
    let mut reg = tuck_cli::builtins::registry();
    let mut r = Registrar::new("tests");
    r.node::<Aim>().unwrap();
    r.node::<AimAtFace>().unwrap();
    r.node::<AimMalformed>().unwrap();
    reg.add(r).unwrap();
    reg
}

fn run(name: &str, tree: &str) -> (RunStatus, serde_json::Value) {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, format!("(main: \"t\", trees: {{ \"t\": {tree} }})")).unwrap();
    let mut c = RunConfig::new(&path);
    c.backend = Some("sim".into());
    c.scenario = Some("none".into());
    c.seed = 3;
    c.tick_period = std::time::Duration::ZERO;
    c.log_dir = Some(dir.join("runs").join(name));
    // A run log appends when its folder is reused: the checks below must see this run's lines only.
    if let Some(d) = &c.log_dir {
        let _ = std::fs::remove_dir_all(d);
    }
    let report = run_episode(&c, registry(), &AtomicBool::new(false));
    (report.status, report.to_json())
}

#[test]
fn observe_then_execute_moves_the_quilt_in_the_simulator() {
    let (status, report) = run(
        "observe_execute",
        r#"Sequence([Observe(rgb: "{rgb}", depth: "{depth}", camera: "{camera}", workspace: "{ws}", truth: "{truth}"),
            DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
            Aim(manipulation: "{m}"),
            Execute(manipulation: "{m}", keypoints: "{kp}", depth: "{depth}", camera: "{camera}", workspace: "{ws}"),
            Observe(rgb: "{rgb}")])"#,
    );
    assert_eq!(status, RunStatus::Success, "{report}");
    assert_eq!(report["actions"], 1);
    let log = std::fs::read_to_string(
        std::path::Path::new(report["log"].as_str().unwrap()).join("events.jsonl"),
    )
    .unwrap();
    for key in [
        "\"key\":\"rgb\"",
        "\"key\":\"depth\"",
        "\"key\":\"camera\"",
        "\"key\":\"ws\"",
        "\"key\":\"truth\"",
    ] {
        assert!(log.contains(key), "{key} written");
    }
}

#[test]
fn a_failed_grasp_fails_execute_and_nothing_to_execute_is_a_fault() {
    let (status, _) = run(
        "failed_grasp",
        r#"Sequence([Aim(g: [0.0, 0.0], manipulation: "{m}"), Execute(manipulation: "{m}", safety: false)])"#,
    );
    assert_eq!(
        status,
        RunStatus::Failure,
        "the empty head-end corner has no quilt to grasp"
    );
    let (status, report) = run("nothing", r#"Execute(manipulation: "{m}", safety: false)"#);
    assert_eq!(status, RunStatus::Failure);
    assert_eq!(report["faults"], 1);
}

#[test]
fn a_release_on_the_face_is_refused_before_the_backend_sees_it() {
    let (status, report) = run(
        "face_release",
        r#"Sequence([Observe(rgb: "{rgb}", depth: "{depth}", camera: "{camera}", workspace: "{ws}", truth: "{truth}"),
            DetectPose(model: "pose.sim", rgb: "{rgb}", truth: "{truth}", keypoints: "{kp}"),
            AimAtFace(keypoints: "{kp}", depth: "{depth}", camera: "{camera}", manipulation: "{m}"),
            Execute(manipulation: "{m}", keypoints: "{kp}", depth: "{depth}", camera: "{camera}", workspace: "{ws}")])"#,
    );
    assert_eq!(status, RunStatus::Failure, "{report}");
    assert_eq!(report["actions"], 0, "nothing reached the arm: {report}");
    let log = std::fs::read_to_string(
        std::path::Path::new(report["log"].as_str().unwrap()).join("events.jsonl"),
    )
    .unwrap();
    assert!(
        log.contains(
            "refused by the safety envelope, nothing was executed: step 1 of 1: release at"
        ),
        "{log}"
    );
}

#[test]
fn without_the_face_inputs_execute_refuses_to_run() {
    let (status, report) = run(
        "no_face_inputs",
        r#"Sequence([Aim(manipulation: "{m}"), Execute(manipulation: "{m}")])"#,
    );
    assert_eq!(status, RunStatus::Failure, "{report}");
    assert_eq!(report["actions"], 0);
    assert_eq!(report["faults"], 1);
}

#[test]
fn a_malformed_step_is_a_fault_before_anything_moves() {
    // A crawl (1e-9 m/s) once kept the arm busy for ever; NaN and ∞ reached the backend with `safety: false`.
    for case in [
        "nan_release",
        "infinite_grasp",
        "crawl",
        "too_fast",
        "zero_lift",
    ] {
        for safety in ["false", "true"] {
            let name = format!("malformed_{case}_{safety}");
            let (status, report) = run(
                &name,
                &format!(
                    r#"Sequence([AimMalformed(case: "{case}", manipulation: "{{m}}"), Execute(manipulation: "{{m}}", safety: {safety})])"#
                ),
            );
            assert_eq!(status, RunStatus::Failure, "{case}: {report}");
            assert_eq!(
                report["faults"], 1,
                "{case}: an error, not a refusal: {report}"
            );
            assert_eq!(
                report["actions"], 0,
                "{case}: nothing reached the arm: {report}"
            );
            let log = std::fs::read_to_string(
                std::path::Path::new(report["log"].as_str().unwrap()).join("events.jsonl"),
            )
            .unwrap();
            assert!(log.contains("step 1 of 1 is malformed"), "{case}: {log}");
        }
    }
}
