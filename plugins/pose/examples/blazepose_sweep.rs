//! How often BlazePose finds the simulated infant, and whether it swaps left and right, over
//! scenarios × seeds (the first frame of each episode):
//!
//!     cargo run --release -p tuck-pose --example blazepose_sweep -- [first_seed] [seeds] [png_dir]
//!
//! A left/right swap: the detected left shoulder lies on the other side of the right shoulder than
//! in the simulator's truth (or the same for the hips). With `png_dir`, writes each frame with
//! the detected keypoints drawn (green left, red right, yellow centre) for a look.

use std::collections::BTreeMap;

use tuck_api::{BackendOptions, Keypoints, RgbImage, Value};
use tuck_pose::BlazePose;

/// Body points compared for the pixel error: shoulders, elbows, wrists, hips, knees, ankles.
const BODY: [usize; 12] = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let first: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let seeds: u64 = args.next().map_or(Ok(4), |s| s.parse())?;
    let png_dir = args.next();
    let registry = tuck_cli::builtins::registry();
    let sim = &registry
        .backends
        .get("sim")
        .ok_or("no sim backend")?
        .factory;
    let mut bp = BlazePose::load_default()?;
    // Thresholds to try, from the environment (defaults: BlazePoseThresholds::default()).
    if let Ok(p) = std::env::var("PRESENCE") {
        bp.thresholds.pose_presence = p.parse()?;
    }
    if let Ok(d) = std::env::var("DETECTION") {
        bp.thresholds.detection_score = d.parse()?;
    }
    let (mut frames, mut found, mut swaps, mut quilt_cut) = (0, 0, 0, 0);
    let mut errors: Vec<f32> = Vec::new();
    for scenario in tuck_sim::scenario::names() {
        let (mut s_found, mut s_swaps) = (0, 0);
        for seed in first..first + seeds {
            let mut backend = sim(&BackendOptions {
                scenario: Some(scenario.into()),
                seed,
                settings: BTreeMap::new(),
            })?;
            let obs = backend.observe()?;
            let Some(Value::Keypoints(truth)) = obs.ground_truth.get("keypoints") else {
                return Err("the sim backend gave no keypoints".into());
            };
            frames += 1;
            let detected = bp.detect(&obs.rgb)?;
            let mut note = "miss".to_string();
            if detected.is_none() {
                // Why: the detector's best score and the landmark model's presence on its region.
                let thresholds = bp.thresholds;
                bp.thresholds.detection_score = 0.01;
                bp.thresholds.pose_presence = 0.0;
                let best = bp.people(&obs.rgb)?.into_iter().next();
                let presence = match best.and_then(|b| b.roi()) {
                    Some(roi) => bp.landmarks(&obs.rgb, &roi)?.map(|l| l.pose_presence),
                    None => None,
                };
                bp.thresholds = thresholds;
                note = format!(
                    "miss (best detection {:?}, presence {presence:?})",
                    best.map(|b| b.person.score)
                );
            }
            if let Some(kp) = &detected {
                found += 1;
                s_found += 1;
                let swapped = swapped(kp, truth, 5, 6) || swapped(kp, truth, 11, 12);
                if swapped {
                    swaps += 1;
                    s_swaps += 1;
                }
                let err: Vec<f32> = BODY
                    .iter()
                    .filter_map(|&k| distance(kp, truth, k))
                    .collect();
                let median = median(err.clone());
                errors.extend(err);
                note = format!(
                    "found{} body median {median:.1} px",
                    if swapped { " SWAPPED" } else { "" }
                );
            }
            // The quilt must stay in view: count its pixels on the image's border.
            if let Some(Value::Mask(q)) = obs.ground_truth.get("mask/quilt") {
                let (w, h) = (q.width as usize, q.height as usize);
                let edge = (0..w * h)
                    .filter(|&k| {
                        let (x, y) = (k % w, k / w);
                        q.data[k] != 0 && (x == 0 || y == 0 || x == w - 1 || y == h - 1)
                    })
                    .count();
                if edge > 0 {
                    quilt_cut += 1;
                    let on = |f: &dyn Fn(usize, usize) -> bool| {
                        (0..w * h).any(|k| q.data[k] != 0 && f(k % w, k / w))
                    };
                    let sides: String = [
                        ("left", on(&|x, _| x == 0)),
                        ("right", on(&|x, _| x == w - 1)),
                        ("top", on(&|_, y| y == 0)),
                        ("bottom", on(&|_, y| y == h - 1)),
                    ]
                    .iter()
                    .filter(|(_, hit)| *hit)
                    .map(|(side, _)| *side)
                    .collect::<Vec<_>>()
                    .join("+");
                    note += &format!(", quilt on the {sides} border ({edge} px)");
                }
            }
            println!("{scenario} {seed}: {note}");
            if let Some(dir) = &png_dir {
                std::fs::create_dir_all(dir)?;
                let path = format!("{dir}/{scenario}_{seed}.png");
                write_png(&path, &obs.rgb, detected.as_ref())?;
                let nose = &truth.points[0];
                let zoomed = zoom(&obs.rgb, nose.x as i32, nose.y as i32 + 20, 80, 4);
                write_png(&format!("{dir}/{scenario}_{seed}_face.png"), &zoomed, None)?;
            }
        }
        println!("== {scenario}: found {s_found}/{seeds}, swaps {s_swaps}");
    }
    println!(
        "TOTAL seeds {first}..{}: found {found}/{frames} ({:.1}%), lr swaps {swaps}, body median {:.1} px, quilt cut by the border in {quilt_cut}",
        first + seeds,
        100.0 * found as f64 / frames.max(1) as f64,
        median(errors)
    );
    Ok(())
}

/// Whether points `l` and `r` lie in the other order along x than the truth's.
fn swapped(kp: &Keypoints, truth: &Keypoints, l: usize, r: usize) -> bool {
    let x = |k: &Keypoints, i: usize| k.points.get(i).map(|p| p.x);
    match (x(kp, l), x(kp, r), x(truth, l), x(truth, r)) {
        (Some(dl), Some(dr), Some(tl), Some(tr)) => (dl - dr) * (tl - tr) < 0.0,
        _ => false,
    }
}

fn distance(kp: &Keypoints, truth: &Keypoints, k: usize) -> Option<f32> {
    let (d, t) = (kp.points.get(k)?, truth.points.get(k)?);
    (d.score > 0.0 && t.score > 0.0).then(|| ((d.x - t.x).powi(2) + (d.y - t.y).powi(2)).sqrt())
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// A `side`-pixel square around (cx, cy), each pixel repeated `k` times each way.
fn zoom(rgb: &RgbImage, cx: i32, cy: i32, side: i32, k: i32) -> RgbImage {
    let mut data = Vec::new();
    for y in 0..side * k {
        for x in 0..side * k {
            let (sx, sy) = (cx - side / 2 + x / k, cy - side / 2 + y / k);
            let inside = sx >= 0 && sy >= 0 && (sx as u32) < rgb.width && (sy as u32) < rgb.height;
            let o = 3 * (sy.max(0) as usize * rgb.width as usize + sx.max(0) as usize);
            data.extend_from_slice(if inside {
                &rgb.data[o..o + 3]
            } else {
                &[0, 0, 0]
            });
        }
    }
    RgbImage {
        width: (side * k) as u32,
        height: (side * k) as u32,
        data,
    }
}

fn write_png(
    path: &str,
    rgb: &RgbImage,
    kp: Option<&Keypoints>,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut data = rgb.data.clone();
    if let Some(kp) = kp {
        for (i, p) in kp.points.iter().enumerate().take(23) {
            if p.score <= 0.0 {
                continue;
            }
            let colour = match i {
                1 | 3 | 5 | 7 | 9 | 11 | 13 | 15 | 17..=19 => [0, 255, 0],
                2 | 4 | 6 | 8 | 10 | 12 | 14 | 16 | 20..=22 => [255, 0, 0],
                _ => [255, 255, 0],
            };
            for dy in -2i32..=2 {
                for dx in -2i32..=2 {
                    let (x, y) = (p.x as i32 + dx, p.y as i32 + dy);
                    if x >= 0 && y >= 0 && (x as u32) < rgb.width && (y as u32) < rgb.height {
                        let o = 3 * (y as usize * rgb.width as usize + x as usize);
                        data[o..o + 3].copy_from_slice(&colour);
                    }
                }
            }
        }
    }
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, rgb.width, rgb.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&data)?;
    Ok(())
}
