//! Image-like blackboard values land in the run log as PNG files that decode back to the same pixels.

mod common;

use serde_json::Value as Json;
use std::path::PathBuf;
use tuck_api::*;
use tuck_runtime::runlog::RunLog;
use tuck_runtime::{tree, ExecOptions, Executor, Outcome};

struct MakeImages;

impl NodeType for MakeImages {
    fn manifest() -> Manifest {
        Manifest::action("MakeImages", "writes one value of each image-like type")
            .output("rgb", Ty::Rgb, "")
            .output("mask", Ty::Mask, "")
            .output("depth", Ty::Depth, "")
            .output("grid", Ty::Grid, "")
            .output("keypoints", Ty::Keypoints, "")
            .output("truth", Ty::Map, "")
    }
    fn create(_: &Params) -> Result<Self, NodeError> {
        Ok(MakeImages)
    }
}

impl Node for MakeImages {
    fn on_start(&mut self, ctx: &mut dyn Context) -> NodeResult {
        ctx.output(
            "rgb",
            RgbImage {
                width: 4,
                height: 2,
                data: (0..24).collect(),
            },
        )?;
        ctx.output(
            "mask",
            Mask {
                width: 3,
                height: 1,
                data: vec![0, 1, 1],
            },
        )?;
        ctx.output(
            "depth",
            DepthImage {
                width: 2,
                height: 1,
                data: vec![0.75, f32::NAN],
            },
        )?;
        let mut grid = Grid::empty();
        grid.levels[GRID_SIZE + 2] = 31;
        ctx.output("grid", grid)?;
        let points = vec![
            Keypoint {
                x: 1.0,
                y: 2.0,
                score: 0.5
            };
            WHOLEBODY_KEYPOINTS
        ];
        ctx.output("keypoints", Keypoints { points })?;
        let big = Mask {
            width: 640,
            height: 480,
            data: (0..640 * 480).map(|i| u8::from(i % 7 == 0)).collect(),
        };
        let truth = Value::Map(
            [
                ("mask/big".to_string(), Value::Mask(big)),
                ("score".to_string(), Value::Float(12.5)),
                (
                    "masks".to_string(),
                    Value::List(vec![Value::Mask(Mask {
                        width: 2,
                        height: 1,
                        data: vec![1, 0],
                    })]),
                ),
            ]
            .into_iter()
            .collect(),
        );
        ctx.output("truth", truth)?;
        Ok(Status::Success)
    }
}

fn decode(path: &PathBuf) -> (png::OutputInfo, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info, buf)
}

/// Runs MakeImages once with a run log in `runs/NAME`; the log's folder and its events.
fn run_make_images(name: &str) -> (PathBuf, Vec<Json>) {
    let mut registry = tuck_cli::builtins::registry();
    let mut r = Registrar::new("tests");
    r.node::<MakeImages>().unwrap();
    registry.add(r).unwrap();
    let path = common::tree_file(
        name,
        &common::single(
            r#"MakeImages(rgb: "{rgb}", mask: "{mask}", depth: "{depth}", grid: "{grid}", keypoints: "{kp}", truth: "{truth}")"#,
        ),
    );
    let spec = tree::load(&path, &mut registry).unwrap();
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("runs")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    let log = RunLog::create(&dir).unwrap();
    let mut exec = Executor::new(
        &spec,
        &registry,
        ExecOptions {
            observers: vec![Box::new(log)],
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(exec.tick(), Outcome::Success);
    drop(exec);

    let events: Vec<Json> = std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    (dir, events)
}

#[test]
fn images_masks_depth_and_grids_are_written_as_png_and_big_values_as_json() {
    let (dir, events) = run_make_images("images");
    let file_of = |key: &str| {
        dir.join(
            events.iter().find(|e| e["key"] == key).unwrap()["file"]
                .as_str()
                .unwrap(),
        )
    };

    let (info, rgb) = decode(&file_of("rgb"));
    assert_eq!(
        (info.width, info.height, info.color_type),
        (4, 2, png::ColorType::Rgb)
    );
    assert_eq!(rgb, (0..24).collect::<Vec<u8>>());
    let (_, mask) = decode(&file_of("mask"));
    assert_eq!(mask, vec![0, 255, 255]);
    let (info, depth) = decode(&file_of("depth"));
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    assert_eq!(depth, vec![0x02, 0xEE, 0, 0], "750 mm, then no reading");
    let (info, grid) = decode(&file_of("grid"));
    assert_eq!((info.width, info.height), (64, 64));
    assert_eq!(grid[GRID_SIZE + 2], 31 * 8);
    let kp_file = file_of("kp");
    assert_eq!(
        kp_file.extension().unwrap(),
        "json",
        "133 keypoints are too big to inline"
    );
    let kp: Value = serde_json::from_str(&std::fs::read_to_string(kp_file).unwrap()).unwrap();
    assert!(matches!(kp, Value::Keypoints(k) if k.points.len() == WHOLEBODY_KEYPOINTS));
}

#[test]
fn images_inside_maps_and_lists_are_png_files_of_their_own() {
    let (dir, events) = run_make_images("nested_images");
    let write = events.iter().find(|e| e["key"] == "truth").unwrap();
    // Small once the mask is out of it: inline.
    let truth = &write["value"]["Map"];
    assert_eq!(
        truth["score"],
        serde_json::json!({ "Float": 12.5 }),
        "{write}"
    );
    let big = dir.join(truth["mask/big"]["file"].as_str().expect("a file"));
    let (info, pixels) = decode(&big);
    assert_eq!((info.width, info.height), (640, 480));
    assert!(pixels
        .iter()
        .enumerate()
        .all(|(i, &p)| p == if i % 7 == 0 { 255 } else { 0 }));
    let small = dir.join(truth["masks"]["List"][0]["file"].as_str().expect("a file"));
    assert_eq!(decode(&small).1, vec![255, 0]);
}
