//! `PredictPlan` and `register`, with a stand-in forward model behind a minimal `Context`.

use std::collections::BTreeMap;

use tuck_api::*;
use tuck_emd::{grid_action, PredictPlan};

/// Moves one unit of quilt from the grasp cell to the release cell per step (a toy dynamics), and records
/// the actions it was given.
struct Toy {
    seen: Vec<GridAction>,
}

impl ForwardModel for Toy {
    fn name(&self) -> &str {
        "toy"
    }
    fn encode(&mut self, s: &Grid) -> Result<Latent, ModelError> {
        Ok(Latent(s.levels.iter().map(|&l| f32::from(l)).collect()))
    }
    fn manipulate(&mut self, l: &[Latent], a: &[GridAction]) -> Result<Vec<Latent>, ModelError> {
        self.seen.extend_from_slice(a);
        Ok(l.iter()
            .zip(a)
            .map(|(l, a)| {
                let mut v = l.0.clone();
                let cell = |x: f32, y: f32| y.round() as usize * GRID_SIZE + x.round() as usize;
                v[cell(a[0], a[1])] -= 1.0;
                v[cell(a[2], a[3])] += 1.0;
                Latent(v)
            })
            .collect())
    }
    fn decode(&mut self, l: &[Latent]) -> Result<Vec<LevelMap>, ModelError> {
        Ok(l.iter().map(|x| x.0.clone()).collect())
    }
}

struct Ctx {
    values: BTreeMap<String, Value>,
    written: BTreeMap<String, Value>,
    model: Toy,
    asked_for: Vec<String>,
}

impl Context for Ctx {
    fn read(&self, port: &str) -> Result<Option<&Value>, NodeError> {
        Ok(self.values.get(port))
    }
    fn write(&mut self, port: &str, value: Value) -> Result<(), NodeError> {
        self.written.insert(port.into(), value);
        Ok(())
    }
    fn backend(&mut self) -> Result<&mut dyn Backend, NodeError> {
        Err(NodeError::Logic("no backend in this test".into()))
    }
    fn forward_model(&mut self, name: &str) -> Result<&mut dyn ForwardModel, NodeError> {
        self.asked_for.push(name.into());
        Ok(&mut self.model)
    }
    fn now_s(&self) -> f64 {
        0.0
    }
    fn path(&self) -> &str {
        "test/PredictPlan"
    }
    fn log(&mut self, _: &str) {}
}

fn ctx(values: Vec<(&str, Value)>) -> Ctx {
    Ctx {
        values: values
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        written: BTreeMap::new(),
        model: Toy { seen: Vec::new() },
        asked_for: Vec::new(),
    }
}

fn grid_m(g: (f64, f64), r: (f64, f64)) -> Manipulation {
    Manipulation {
        grasp: Target::Grid { x: g.0, y: g.1 },
        release: Target::Grid { x: r.0, y: r.1 },
        lift_m: 0.15,
        speed_mps: 0.4,
    }
}

fn node(model: &str) -> PredictPlan {
    let mut params = Params::default();
    params
        .values
        .insert("model".into(), Value::Text(model.into()));
    <PredictPlan as NodeType>::create(&params).unwrap()
}

#[test]
fn writes_the_grid_predicted_after_the_whole_plan() {
    let mut start = Grid::empty();
    start.levels[10 * GRID_SIZE + 5] = 3;
    let plan = Plan {
        steps: vec![
            grid_m((5.0, 10.0), (40.0, 20.0)),
            grid_m((5.0, 10.0), (40.0, 20.0)),
        ],
    };
    let mut c = ctx(vec![("grid", start.into()), ("plan", plan.into())]);
    let mut n = node("emd.voxel");
    assert_eq!(n.on_start(&mut c).unwrap(), Status::Success);
    assert_eq!(c.asked_for, ["emd.voxel"]);
    assert_eq!(c.model.seen, [[5.0, 10.0, 40.0, 20.0]; 2]);
    let Some(Value::Grid(out)) = c.written.get("predicted") else {
        panic!("no grid written: {:?}", c.written.keys())
    };
    assert_eq!(out.levels[10 * GRID_SIZE + 5], 1);
    assert_eq!(out.levels[20 * GRID_SIZE + 40], 2);
    assert_eq!(out.levels.iter().map(|&l| u32::from(l)).sum::<u32>(), 3);
}

#[test]
fn world_targets_need_the_workspace_and_map_through_it() {
    let w = Workspace {
        center_x: 0.0,
        center_y: 0.0,
        size: 0.64,
    };
    let (x, y) = w.grid_to_world(12.0, 30.0);
    let m = Manipulation {
        grasp: Target::World { x, y, z: 0.0 },
        release: Target::Grid { x: 1.0, y: 2.0 },
        lift_m: 0.15,
        speed_mps: 0.4,
    };
    let a = grid_action(&m, Some(&w)).unwrap();
    assert!(
        (a[0] - 12.0).abs() < 1e-4 && (a[1] - 30.0).abs() < 1e-4,
        "{a:?}"
    );
    assert_eq!(&a[2..], &[1.0, 2.0]);

    let mut c = ctx(vec![
        ("grid", Grid::empty().into()),
        ("manipulation", m.clone().into()),
    ]);
    let e = node("emd.depth").on_start(&mut c).unwrap_err().to_string();
    assert!(e.contains("workspace"), "{e}");
    let mut c = ctx(vec![
        ("grid", Grid::empty().into()),
        ("manipulation", m.into()),
        ("workspace", w.into()),
    ]);
    assert_eq!(node("emd.depth").on_start(&mut c).unwrap(), Status::Success);
    assert_eq!(c.asked_for, ["emd.depth"]);
}

#[test]
fn plan_and_manipulation_are_exclusive_and_one_is_needed() {
    let m = grid_m((1.0, 1.0), (2.0, 2.0));
    let both = vec![
        ("grid", Grid::empty().into()),
        ("manipulation", m.clone().into()),
        ("plan", Plan { steps: vec![m] }.into()),
    ];
    let e = node("emd.depth")
        .on_start(&mut ctx(both))
        .unwrap_err()
        .to_string();
    assert!(e.contains("not both"), "{e}");
    let e = node("emd.depth")
        .on_start(&mut ctx(vec![("grid", Grid::empty().into())]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nothing to predict"), "{e}");
}

#[test]
fn register_declares_the_three_models_and_the_node() {
    let mut r = Registrar::new("test");
    tuck_emd::register(&mut r).unwrap();
    let models: Vec<&str> = r.models.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(models, ["emd.depth", "emd.voxel", "emd.cautious"]);
    let m = &r.nodes[0].manifest;
    assert_eq!(m.name, "PredictPlan");
    assert!(m.find_input("grid").is_some_and(|p| p.required));
    assert!(m.find_output("predicted").is_some());
    assert_eq!(
        m.find_param("model").and_then(|p| p.default.clone()),
        Some(Value::Text("emd.depth".into()))
    );
    // Registering twice into one registrar is refused by name.
    assert!(tuck_emd::register(&mut r).is_err());
}
