//! `tuck perceive --out`: one overlay PNG per episode from what the perceive subtree left on its
//! blackboard — infant (blue) and quilt (green) masks, the quilt's hull, the interferences (red, their
//! lowest points as large dots), the quilt prompt points (cyan) and the keypoints (yellow; the truth's in
//! white, so a pose error shows as the gap between the two).

use super::subtree::Run;
use crate::overlay::{Canvas, BLUE, CYAN, GREEN, RED, WHITE, YELLOW};
use std::path::Path;
use tuck_api::Value;
use tuck_envelopment::mask_hull;

pub fn draw(dir: &Path, scenario: &str, seed: u64, run: &Run) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let rgb = match &run.rgb {
        Some(Value::Rgb(rgb)) => rgb,
        _ => &run.observation.rgb,
    };
    let mut c = Canvas::from_image(rgb);
    if let Some(Value::Mask(m)) = &run.infant {
        c.tint(m, BLUE, 0.35);
    }
    if let Some(Value::Mask(m)) = &run.quilt {
        c.tint(m, GREEN, 0.35);
        c.polygon(&mask_hull(m), GREEN);
    }
    let interferences = match &run.interferences {
        Some(Value::Interferences(list)) => list.as_slice(),
        _ => &[],
    };
    for m in interferences.iter().filter_map(|i| i.mask.as_ref()) {
        c.tint(m, RED, 0.5);
    }
    if let Some(Value::Keypoints(k)) = &run.quilt_points {
        for p in &k.points {
            c.dot([f64::from(p.x), f64::from(p.y)], 3.0, CYAN);
        }
    }
    if let Some(Value::Keypoints(k)) = run.observation.ground_truth.get("keypoints") {
        for p in k.points.iter().filter(|k| k.score > 0.0) {
            c.dot([f64::from(p.x), f64::from(p.y)], 1.5, WHITE);
        }
    }
    if let Some(Value::Keypoints(k)) = &run.keypoints {
        for p in k.points.iter().filter(|k| k.score > 0.0) {
            c.dot([f64::from(p.x), f64::from(p.y)], 2.0, YELLOW);
        }
    }
    for i in interferences {
        c.dot([f64::from(i.lowest[0]), f64::from(i.lowest[1])], 5.0, RED);
    }
    c.write_png(&dir.join(format!("{scenario}_seed{seed}_perception.png")))
}
