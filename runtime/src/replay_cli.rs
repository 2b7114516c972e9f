//! `tuck replay RUN_DIR`: a run log rendered as annotated frames — the camera image with the infant
//! (magenta) and quilt (green) masks, the keypoints, the planned grasp → release arrows, and a bar for the score after the
//! manipulations done so far — showing the log is enough to understand a run afterwards.

use crate::overlay::{Canvas, GREEN, MAGENTA, RED, WHITE, YELLOW};
use serde_json::Value as Json;
use std::path::{Path, PathBuf};
use tuck_api::{Camera, Keypoints, Mask, Plan, RgbImage, Target, Value, Workspace};

/// What the log has said so far.
#[derive(Default)]
struct Scene {
    rgb: Option<RgbImage>,
    infant: Option<Mask>,
    quilt: Option<Mask>,
    keypoints: Option<Keypoints>,
    camera: Option<Camera>,
    workspace: Option<Workspace>,
    plan: Option<Plan>,
    /// Manipulations started so far (Execute's "step k of n" lines).
    actions: usize,
}

fn read_png(path: &Path) -> Result<(u32, u32, png::ColorType, Vec<u8>), String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    buf.truncate(info.buffer_size());
    Ok((info.width, info.height, info.color_type, buf))
}

/// The value an event wrote: inline, or in the file next to the log.
fn value_of(dir: &Path, event: &Json) -> Result<Option<Value>, String> {
    if let Some(file) = event["file"].as_str() {
        let path = dir.join(file);
        if file.ends_with(".png") {
            let (w, h, colour, data) = read_png(&path)?;
            return Ok(match (event["type"].as_str(), colour) {
                (Some("Rgb"), png::ColorType::Rgb) => Some(Value::Rgb(RgbImage {
                    width: w,
                    height: h,
                    data,
                })),
                (Some("Mask"), png::ColorType::Grayscale) => Some(Value::Mask(Mask {
                    width: w,
                    height: h,
                    data: data.iter().map(|&v| u8::from(v > 127)).collect(),
                })),
                _ => None,
            });
        }
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        return Ok(serde_json::from_str(&text).ok());
    }
    Ok(serde_json::from_value(event["value"].clone()).ok())
}

fn pixel(scene: &Scene, t: &Target) -> Option<[f64; 2]> {
    let (camera, ws) = (scene.camera.as_ref()?, scene.workspace.as_ref()?);
    let (x, y) = match *t {
        Target::World { x, y, .. } => (x, y),
        Target::Grid { x, y } => ws.grid_to_world(x, y),
    };
    let (u, v, _) =
        tuck_resolve::geometry::world_to_pixel(camera, nalgebra::Point3::new(x, y, 0.0))?;
    Some([u, v])
}

fn arrow(c: &mut Canvas, a: [f64; 2], b: [f64; 2]) {
    c.line(a, b, RED);
    c.dot(a, 4.0, RED);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt();
    if len > 1e-6 {
        let (ux, uy) = (dx / len, dy / len);
        for side in [-1.0, 1.0] {
            c.line(
                b,
                [
                    b[0] - 12.0 * ux - side * 6.0 * uy,
                    b[1] - 12.0 * uy + side * 6.0 * ux,
                ],
                RED,
            );
        }
    }
}

fn render(scene: &Scene, score: Option<f64>) -> Option<Canvas> {
    let mut c = Canvas::from_image(scene.rgb.as_ref()?);
    if let Some(m) = &scene.infant {
        c.tint(m, MAGENTA, 0.45);
    }
    if let Some(m) = &scene.quilt {
        c.tint(m, GREEN, 0.45);
    }
    if let Some(k) = &scene.keypoints {
        for p in k.points.iter().filter(|p| p.score > 0.3) {
            c.dot([f64::from(p.x), f64::from(p.y)], 2.5, YELLOW);
        }
    }
    if let Some(plan) = &scene.plan {
        for m in &plan.steps {
            if let (Some(a), Some(b)) = (pixel(scene, &m.grasp), pixel(scene, &m.release)) {
                arrow(&mut c, a, b);
            }
        }
    }
    // The score as a bar on the right edge: full height is 100.
    if let Some(s) = score {
        let (w, h) = (f64::from(c.width), f64::from(c.height));
        let top = h - (h - 20.0) * (s / 100.0).clamp(0.0, 1.0) - 10.0;
        for x in 0..10 {
            let x = w - 16.0 + f64::from(x);
            c.line([x, h - 10.0], [x, top], WHITE);
            c.line([x, top], [x, top + 1.0], RED);
        }
    }
    Some(c)
}

pub fn run(run_dir: &Path, out: Option<PathBuf>) -> Result<(), String> {
    let events = std::fs::read_to_string(run_dir.join("events.jsonl"))
        .map_err(|e| format!("{}: {e} (not a run log folder?)", run_dir.display()))?;
    let summary: Json = std::fs::read_to_string(run_dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Json::Null);
    let history: Vec<f64> = summary["score_history"]
        .as_array()
        .map(|a| a.iter().filter_map(Json::as_f64).collect())
        .unwrap_or_default();
    let out = out.unwrap_or_else(|| run_dir.join("replay"));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut scene = Scene::default();
    let mut frames = 0usize;
    let score_now = |s: &Scene| {
        history
            .get(s.actions.min(history.len().saturating_sub(1)))
            .copied()
    };
    let emit = |scene: &Scene, frames: &mut usize| -> Result<(), String> {
        if let Some(c) = render(scene, score_now(scene)) {
            c.write_png(&out.join(format!("frame_{:03}.png", *frames)))?;
            *frames += 1;
        }
        Ok(())
    };
    for line in events.lines() {
        let Ok(e) = serde_json::from_str::<Json>(line) else {
            continue;
        };
        match e["event"].as_str() {
            Some("log") => {
                let m = e["message"].as_str().unwrap_or("");
                if m.starts_with("step ") && m.contains(" of ") {
                    scene.actions += 1;
                }
            }
            Some("write") => {
                let key = e["key"].as_str().unwrap_or("");
                match value_of(run_dir, &e)? {
                    Some(Value::Rgb(img)) => {
                        // A new observation: the previous one, with what was decided on it, is a frame.
                        emit(&scene, &mut frames)?;
                        scene.rgb = Some(img);
                        scene.plan = None;
                    }
                    Some(Value::Mask(m)) if key.contains("infant") => scene.infant = Some(m),
                    Some(Value::Mask(m)) if key.contains("quilt") => scene.quilt = Some(m),
                    Some(Value::Keypoints(k)) => scene.keypoints = Some(k),
                    Some(Value::Camera(c)) => scene.camera = Some(c),
                    Some(Value::Workspace(w)) => scene.workspace = Some(w),
                    Some(Value::Plan(p)) => scene.plan = Some(p),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    emit(&scene, &mut frames)?;
    println!(
        "{}",
        serde_json::json!({"frames": frames, "out": out, "actions": scene.actions, "score_history": history})
    );
    Ok(())
}
