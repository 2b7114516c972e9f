//! Backends and forward models come from plugins through the registrar and reach nodes through the context.

mod common;

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use tuck_api::*;
use tuck_runtime::run::{run_episode, RunConfig, RunStatus};
use tuck_runtime::Registry;

/// An arm that takes `ticks` polls to finish a move.
struct SlowArm {
    calls: Arc<Mutex<Vec<String>>>,
    polls_left: u32,
    seed: u64,
}

impl Backend for SlowArm {
    fn name(&self) -> &str {
        "slow-arm"
    }
    fn observe(&mut self) -> Result<Observation, BackendError> {
        Err(BackendError::Unavailable("no camera".into()))
    }
    fn start(&mut self, _: &Manipulation) -> Result<(), BackendError> {
        self.calls
            .lock()
            .unwrap()
            .push(format!("start seed={}", self.seed));
        self.polls_left = 2;
        Ok(())
    }
    fn poll(&mut self) -> Result<Motion, BackendError> {
        if self.polls_left == 0 {
            return Ok(Motion::Done);
        }
        self.polls_left -= 1;
        Ok(Motion::Moving { progress: 0.5 })
    }
    fn stop(&mut self) -> Result<(), BackendError> {
        self.calls.lock().unwrap().push("stop".into());
        Ok(())
    }
}

/// Starts a move and polls it; halting stops the arm.
struct Move;

impl NodeType for Move {
    fn manifest() -> Manifest {
        Manifest::action("Move", "moves the arm")
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(Move)
    }
}

impl Node for Move {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let m = Manipulation {
            grasp: Target::Grid { x: 1.0, y: 1.0 },
            release: Target::Grid { x: 9.0, y: 9.0 },
            lift_m: 0.1,
            speed_mps: 0.1,
        };
        ctx.backend()?.start(&m)?;
        Ok(Status::Running)
    }
    fn on_running(&mut self, ctx: &mut dyn Context) -> NodeResult {
        match ctx.backend()?.poll()? {
            Motion::Done => Ok(Status::Success),
            Motion::Failed(why) => Err(NodeError::Data(why)),
            _ => Ok(Status::Running),
        }
    }
    fn on_halted(&mut self, ctx: &mut dyn Context) -> Result<(), NodeError> {
        Ok(ctx.backend()?.stop()?)
    }
}

/// Adds one level to every cell per action.
struct AddOne;

impl ForwardModel for AddOne {
    fn name(&self) -> &str {
        "add-one"
    }
    fn encode(&mut self, s: &Grid) -> Result<Latent, ModelError> {
        Ok(Latent(s.levels.iter().map(|&l| l as f32).collect()))
    }
    fn manipulate(&mut self, l: &[Latent], _: &[GridAction]) -> Result<Vec<Latent>, ModelError> {
        Ok(l.iter()
            .map(|x| Latent(x.0.iter().map(|v| v + 1.0).collect()))
            .collect())
    }
    fn decode(&mut self, l: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        Ok(l.iter().map(|x| x.0.clone()).collect())
    }
}

/// Predicts a 3-step plan with the model named in its parameter and writes the mean level.
struct Predict {
    model: String,
}

impl NodeType for Predict {
    fn manifest() -> Manifest {
        Manifest::action("Predict", "predicts a plan")
            .param("model", "add-one", "model")
            .output("mean", Ty::Float, "")
    }
    fn create(p: &Params) -> Result<Self, NodeError> {
        Ok(Predict {
            model: p.get("model")?,
        })
    }
}

impl Node for Predict {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        let model = ctx.forward_model(&self.model)?;
        let z = model.encode(&Grid::empty())?;
        let out = model.predict(&z, &[vec![[0.0; 4]; 3]])?;
        let mean = out[0].iter().sum::<f32>() / out[0].len() as f32;
        ctx.output("mean", mean as f64)?;
        Ok(Status::Success)
    }
}

fn registry(calls: Arc<Mutex<Vec<String>>>) -> Registry {
    let mut reg = tuck_cli::builtins::registry();
    let mut r = Registrar::new("tests");
    r.node::<Move>().unwrap();
    r.node::<Predict>().unwrap();
    r.backend(
        "slow-arm",
        "an arm that needs two polls",
        move |o: &BackendOptions| {
            Ok(SlowArm {
                calls: calls.clone(),
                polls_left: 0,
                seed: o.seed,
            })
        },
    )
    .unwrap();
    r.forward_model("add-one", "adds a level per action", || Ok(AddOne))
        .unwrap();
    reg.add(r).unwrap();
    reg
}

fn config(name: &str, tree: &str) -> RunConfig {
    let mut c = RunConfig::new(common::tree_file(name, &common::single(tree)));
    c.log_dir = Some(
        std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
            .join("runs")
            .join(name),
    );
    c.tick_period = std::time::Duration::ZERO;
    c
}

#[test]
fn a_registered_backend_is_chosen_by_name_and_created_from_the_run_options() {
    let calls = Arc::new(Mutex::new(Vec::new()));
    let mut c = config("backend_move", "Sequence([Move, Move])");
    c.backend = Some("slow-arm".into());
    c.seed = 7;
    let report = run_episode(&c, registry(calls.clone()), &AtomicBool::new(false));
    assert_eq!(report.status, RunStatus::Success, "{:?}", report.error);
    // Each move: start, two polls still moving, a poll that finds it done (the next move starts that tick).
    assert_eq!(report.ticks, 7);
    assert_eq!(*calls.lock().unwrap(), vec!["start seed=7", "start seed=7"]);
}

#[test]
fn a_timeout_halts_the_move_and_the_node_stops_the_arm() {
    let calls = Arc::new(Mutex::new(Vec::new()));
    let mut c = config("backend_timeout", "Timeout(0.000001, Move)");
    c.backend = Some("slow-arm".into());
    c.tick_period = std::time::Duration::from_millis(2);
    let report = run_episode(&c, registry(calls.clone()), &AtomicBool::new(false));
    assert_eq!(report.status, RunStatus::Failure);
    assert_eq!(*calls.lock().unwrap(), vec!["start seed=0", "stop"]);
}

#[test]
fn without_a_backend_a_world_node_fails_with_a_clear_fault() {
    let c = config("no_backend", "Move");
    let report = run_episode(&c, registry(Arc::default()), &AtomicBool::new(false));
    assert_eq!(report.status, RunStatus::Failure);
    let summary = std::fs::read_to_string(report.log.unwrap().join("summary.json")).unwrap();
    assert!(
        summary.contains("Move needs a backend; run the tree with --backend NAME"),
        "{summary}"
    );
}

#[test]
fn an_unknown_backend_lists_the_known_ones() {
    let mut c = config("unknown_backend", "Move");
    c.backend = Some("warp".into());
    let report = run_episode(&c, registry(Arc::default()), &AtomicBool::new(false));
    assert_eq!(report.status, RunStatus::Error);
    assert_eq!(
        report.error.unwrap(),
        "unknown backend `warp`; available: none, sim, slow-arm, zenoh"
    );
}

#[test]
fn forward_models_are_created_on_first_use_and_chain_plans() {
    let c = config(
        "model",
        r#"Sequence([Predict(mean: "{m}"), Compare(a: "{m}", op: "==", b: 3.0)])"#,
    );
    let report = run_episode(&c, registry(Arc::default()), &AtomicBool::new(false));
    assert_eq!(
        report.status,
        RunStatus::Success,
        "a 3-step plan adds 3 levels"
    );

    let c = config(
        "model_missing",
        r#"Predict(model: "no.such.model", mean: "{m}")"#,
    );
    let report = run_episode(&c, registry(Arc::default()), &AtomicBool::new(false));
    assert_eq!(report.status, RunStatus::Failure);
    let summary = std::fs::read_to_string(report.log.unwrap().join("summary.json")).unwrap();
    assert!(
        summary.contains("no forward model `no.such.model` is registered; known: add-one"),
        "{summary}"
    );
}

#[test]
fn values_round_trip_through_json() {
    let v = Value::Plan(Plan {
        steps: vec![Manipulation {
            grasp: Target::Grid { x: 3.0, y: 4.0 },
            release: Target::World {
                x: 0.1,
                y: 0.2,
                z: 0.0,
            },
            lift_m: 0.1,
            speed_mps: 0.05,
        }],
    });
    let text = serde_json::to_string(&v).unwrap();
    assert_eq!(serde_json::from_str::<Value>(&text).unwrap(), v);
    let m = Value::Map(
        [(
            "k".to_string(),
            Value::List(vec![Value::Int(1), Value::Text("x".into())]),
        )]
        .into(),
    );
    assert_eq!(
        serde_json::from_str::<Value>(&serde_json::to_string(&m).unwrap()).unwrap(),
        m
    );
}
