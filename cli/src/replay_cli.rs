//! `tuck replay RUN_DIR`: a run log rendered as annotated frames — the camera image with the infant
//! (magenta) and quilt (green) masks, the keypoints, the planned grasp → release arrows, and a bar for the score after the
//! manipulations done so far, written out with the action count in a box at the top left — showing
//! the log is enough to understand a run afterwards.

use crate::overlay::{text_size, Canvas, BLACK, GREEN, MAGENTA, RED, WHITE, YELLOW};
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
    /// Manipulations done when this frame's image was taken: its score and caption are those of that
    /// moment, not of the plan drawn on it (whose steps are logged before the next image).
    observed_after: usize,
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

/// The caption's lines: the score (if known) and the manipulations done so far out of the run's total.
fn caption(score: Option<f64>, actions: usize, total: Option<usize>) -> String {
    let score = match score {
        Some(s) if s.is_finite() => format!("score {s:.1}"),
        _ => "score n/a".into(),
    };
    match total {
        Some(t) => format!("{score}\naction {actions} / {t}"),
        None => format!("{score}\naction {actions}"),
    }
}

/// `text` in white on a darkened box at the top-left corner, so it reads over any image; returns the
/// box (x0, y0, x1, y1).
fn caption_box(c: &mut Canvas, text: &str) -> [i64; 4] {
    // Doubled font unless the image is too small for it.
    let scale = if c.width >= 320 { 2 } else { 1 };
    let pad = 3 * i64::from(scale);
    let (w, h) = text_size(text, scale);
    let r = [4, 4, 4 + 2 * pad + i64::from(w), 4 + 2 * pad + i64::from(h)];
    c.rect(r[0], r[1], r[2], r[3], BLACK, 0.65);
    c.text(
        [(r[0] + pad) as f64, (r[1] + pad) as f64],
        text,
        WHITE,
        scale,
    );
    r
}

fn render(scene: &Scene, score: Option<f64>, total: Option<usize>) -> Option<Canvas> {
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
    caption_box(&mut c, &caption(score, scene.observed_after, total));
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
    // The run's manipulations: the summary's count, else one per score after the first.
    let total = summary["actions"]
        .as_u64()
        .map(|n| n as usize)
        .or_else(|| history.len().checked_sub(1));
    let out = out.unwrap_or_else(|| run_dir.join("replay"));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut scene = Scene::default();
    let mut frames = 0usize;
    let score_now = |s: &Scene| {
        history
            .get(s.observed_after.min(history.len().saturating_sub(1)))
            .copied()
    };
    // Per frame: the manipulations done when its image was taken.
    let mut frame_actions: Vec<usize> = Vec::new();
    let mut emit = |scene: &Scene, frames: &mut usize| -> Result<(), String> {
        if let Some(c) = render(scene, score_now(scene), total) {
            c.write_png(&out.join(format!("frame_{:03}.png", *frames)))?;
            *frames += 1;
            frame_actions.push(scene.observed_after);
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
                        scene.observed_after = scene.actions;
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
        serde_json::json!({"frames": frames, "out": out, "actions": scene.actions, "score_history": history, "frame_actions": frame_actions})
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_caption_writes_the_score_and_the_action_count() {
        assert_eq!(caption(Some(71.42), 3, Some(6)), "score 71.4\naction 3 / 6");
        assert_eq!(caption(None, 0, None), "score n/a\naction 0");
        assert_eq!(
            caption(Some(f64::NAN), 1, Some(2)),
            "score n/a\naction 1 / 2"
        );
    }

    #[test]
    fn a_frame_has_the_caption_in_a_dark_box_over_the_image_and_keeps_the_score_bar() {
        let grey = 200u8;
        let scene = Scene {
            rgb: Some(RgbImage {
                width: 400,
                height: 300,
                data: vec![grey; 400 * 300 * 3],
            }),
            actions: 3,
            observed_after: 3,
            ..Scene::default()
        };
        let c = render(&scene, Some(71.4), Some(6)).expect("a frame");
        let at = |x: i64, y: i64| {
            let i = ((y * 400 + x) * 3) as usize;
            [c.data[i], c.data[i + 1], c.data[i + 2]]
        };
        let (w, h) = text_size("score 71.4\naction 3 / 6", 2);
        let r = caption_box(
            &mut Canvas::from_image(scene.rgb.as_ref().unwrap()),
            &caption(Some(71.4), 3, Some(6)),
        );
        assert_eq!(r, [4, 4, 4 + 12 + i64::from(w), 4 + 12 + i64::from(h)]);
        let (mut white, mut dark) = (0, 0);
        for y in r[1]..r[3] {
            for x in r[0]..r[2] {
                match at(x, y) {
                    p if p == WHITE => white += 1,
                    p if p[0] < grey / 2 => dark += 1,
                    p => panic!("({x}, {y}) is {p:?}"),
                }
            }
        }
        assert!(white > 200 && dark > white, "{white} white, {dark} dark");
        // Outside the box the image is untouched, and the score bar is still on the right edge.
        assert_eq!(at(r[2] + 1, 10), [grey; 3]);
        assert_eq!(at(388, 285), WHITE);
        // The caption reads the same as the text drawn alone on the same box.
        let mut alone = Canvas::from_image(scene.rgb.as_ref().unwrap());
        alone.rect(r[0], r[1], r[2], r[3], BLACK, 0.65);
        alone.text([10.0, 10.0], "score 71.4\naction 3 / 6", WHITE, 2);
        for y in r[1]..r[3] {
            for x in r[0]..r[2] {
                let i = ((y * 400 + x) * 3) as usize;
                assert_eq!(&alone.data[i..i + 3], &at(x, y), "({x}, {y})");
            }
        }
    }
}
