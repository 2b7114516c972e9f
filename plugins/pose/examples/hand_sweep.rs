//! What the hand stage (src/blazepose/hands.rs) makes of the simulated infant's mitten hands, over
//! scenarios × seeds (the first frame of each episode):
//!
//!     cargo run --release -p tuck-pose --example hand_sweep -- [first_seed] [seeds] [png_dir]
//!
//! Per hand BlazePose sees with a visible wrist: both passes' hand presence (below the gate too),
//! whether the stage keeps the hand (presence ≥ 0.5 on both), and the distance from the hand's
//! wrist point, and from BlazePose's own wrist, to the simulator's true wrist (the only hand
//! point the simulator defines). With `png_dir`, writes each frame and its hand crops (first
//! pass) as PNGs, for a look or for MediaPipe's own pipelines to be run on
//! (`scripts/mediapipe_reference.py png_dir/*[0-9].png`).

use std::collections::BTreeMap;

use tuck_api::{BackendOptions, RgbImage, Value};
use tuck_pose::blazepose::hands::{
    default_hand_path, roi_from_hand, roi_from_pose, HandModel, Side, HAND_INPUT_SIZE,
    HAND_PRESENCE, POSE_ROI_SCALE,
};
use tuck_pose::blazepose::roi::{tensor, Border};
use tuck_pose::BlazePose;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let first: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let seeds: u64 = args.next().map_or(Ok(16), |s| s.parse())?;
    let png_dir = args.next();
    let registry = tuck_cli::builtins::registry();
    let sim = &registry
        .backends
        .get("sim")
        .ok_or("no sim backend")?
        .factory;
    let mut bp = BlazePose::load_default()?;
    let mut hands = HandModel::load(default_hand_path())?;
    let (mut frames, mut people, mut regions, mut kept) = (0, 0, 0, 0);
    let mut presences: Vec<f32> = Vec::new();
    // (hand model's wrist, BlazePose's wrist) errors of the kept hands, pixels.
    let mut wrist_errors: Vec<(f32, f32)> = Vec::new();
    for scenario in tuck_sim::scenario::names() {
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
            if let Some(dir) = &png_dir {
                std::fs::create_dir_all(dir)?;
                write_png(&format!("{dir}/{scenario}_{seed}.png"), &obs.rgb)?;
            }
            let Some(pose) = bp.detect_landmarks(&obs.rgb)? else {
                println!("{scenario} {seed}: no person");
                continue;
            };
            people += 1;
            let mut note = Vec::new();
            for side in Side::BOTH {
                let Some(roi) = roi_from_pose(&pose.landmarks, side, POSE_ROI_SCALE) else {
                    note.push(format!("{side:?}: wrist hidden"));
                    continue;
                };
                regions += 1;
                let one = hands.run(&obs.rgb, &roi)?;
                let two = match roi_from_hand(&one.points) {
                    Some(next) => Some(hands.run(&obs.rgb, &next)?),
                    None => None,
                };
                let best = two
                    .as_ref()
                    .map_or(one.presence, |t| t.presence.max(one.presence));
                presences.push(best);
                let keep = one.presence >= HAND_PRESENCE
                    && two.as_ref().is_some_and(|t| t.presence >= HAND_PRESENCE);
                let (wrist, pose_wrist) = match side {
                    Side::Left => (9, 15),
                    Side::Right => (10, 16),
                };
                let t = truth.points[wrist];
                let final_wrist = two.as_ref().unwrap_or(&one).points[0];
                let error = (final_wrist[0] - t.x).hypot(final_wrist[1] - t.y);
                let bp_wrist = &pose.landmarks[pose_wrist];
                let bp_error = (bp_wrist.x - t.x).hypot(bp_wrist.y - t.y);
                if keep {
                    kept += 1;
                    wrist_errors.push((error, bp_error));
                }
                note.push(format!(
                    "{side:?}: presence {:.4} then {:.4}{}, wrist {error:.1} px from the truth \
                     (BlazePose's {bp_error:.1})",
                    one.presence,
                    two.as_ref().map_or(f32::NAN, |t| t.presence),
                    if keep { " KEPT" } else { "" }
                ));
                if let Some(dir) = &png_dir {
                    std::fs::create_dir_all(dir)?;
                    if let Some(crop) = tensor(
                        &obs.rgb,
                        &roi,
                        HAND_INPUT_SIZE,
                        (0.0, 255.0),
                        Border::Replicate,
                    ) {
                        let rgb = RgbImage {
                            width: HAND_INPUT_SIZE as u32,
                            height: HAND_INPUT_SIZE as u32,
                            data: crop.iter().map(|&v| v as u8).collect(),
                        };
                        write_png(&format!("{dir}/{scenario}_{seed}_{side:?}.png"), &rgb)?;
                    }
                }
            }
            println!("{scenario} {seed}: {}", note.join("; "));
        }
    }
    presences.sort_by(f32::total_cmp);
    let median = presences
        .get(presences.len() / 2)
        .copied()
        .unwrap_or(f32::NAN);
    let max = presences.last().copied().unwrap_or(f32::NAN);
    println!(
        "== {frames} frames, a person in {people}, {regions} hand regions from the pose; \
         hands kept (presence >= {HAND_PRESENCE} on both passes): {kept}; \
         best presence per region: median {median:.4}, max {max:.4}; \
         kept hands' wrist error (hand model, BlazePose): {wrist_errors:?} px"
    );
    Ok(())
}

fn write_png(path: &str, rgb: &RgbImage) -> Result<(), Box<dyn std::error::Error>> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut encoder = png::Encoder::new(file, rgb.width, rgb.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&rgb.data)?;
    Ok(())
}
