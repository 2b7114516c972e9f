//! The segmenter on simulator frames, scored against the simulator's ground-truth masks: the infant from
//! its head keypoints, the quilt from points on it with negative points on the infant, with and without
//! depth; plus the contract (errors, determinism, odd input).
//!
//! The sweeps render 9 scenarios × 3 seeds once (shared by the tests, rendered in parallel). An
//! unoptimised build takes seed 0 only, so `cargo test` in the dev profile stays quick; `--release` runs
//! all 27. `wide_sweep` (ignored) covers 16 seeds and prints the table.

use std::sync::OnceLock;
use std::time::Instant;
use tuck_api::{Backend, BackendOptions, DepthImage, Mask, RgbImage, Value};
use tuck_segment::{segment, support_plane, Prompt, SegmentError, SegmentParams};

/// One rendered frame with what the tests prompt and score with.
struct Frame {
    name: String,
    rgb: RgbImage,
    depth: DepthImage,
    infant: Mask,
    quilt: Mask,
    head: Mask,
    /// Visible head keypoints (nose, eyes, ears).
    head_points: Vec<[f32; 2]>,
    quilt_points: Vec<[f32; 2]>,
    infant_points: Vec<[f32; 2]>,
}

fn mask(o: &tuck_api::Observation, key: &str) -> Mask {
    match o.ground_truth.get(key) {
        Some(Value::Mask(m)) => m.clone(),
        other => panic!("{key}: {other:?}"),
    }
}

/// `n` points inside `m`, at least `margin` pixels from its outline: the pixels of a 4-pixel lattice that
/// qualify, taken at even intervals in raster order. Deterministic.
fn points_inside(m: &Mask, n: usize, margin: usize) -> Vec<[f32; 2]> {
    let (w, h) = (m.width as usize, m.height as usize);
    let deep = |x: usize, y: usize| {
        x >= margin
            && y >= margin
            && x + margin < w
            && y + margin < h
            && (y - margin..=y + margin)
                .all(|yy| (x - margin..=x + margin).all(|xx| m.data[yy * w + xx] == 1))
    };
    let lattice: Vec<[f32; 2]> = (0..h)
        .step_by(4)
        .flat_map(|y| (0..w).step_by(4).map(move |x| (x, y)))
        .filter(|&(x, y)| deep(x, y))
        .map(|(x, y)| [x as f32 + 0.5, y as f32 + 0.5])
        .collect();
    if lattice.is_empty() {
        return lattice;
    }
    let step = lattice.len() as f32 / n as f32;
    (0..n)
        .map(|k| lattice[((k as f32 + 0.5) * step) as usize])
        .collect()
}

fn render(name: &str, seed: u64) -> Frame {
    let mut sim = tuck_sim::SimBackend::new(&BackendOptions {
        scenario: Some(name.to_string()),
        seed,
        ..Default::default()
    })
    .unwrap();
    let o = sim.observe().unwrap();
    let Some(Value::Keypoints(k)) = o.ground_truth.get("keypoints") else {
        panic!("no keypoints");
    };
    let head_points = k.points[..5]
        .iter()
        .filter(|p| p.score >= 0.5)
        .map(|p| [p.x, p.y])
        .collect();
    let (infant, quilt) = (mask(&o, "mask/infant"), mask(&o, "mask/quilt"));
    Frame {
        name: format!("{name}/{seed}"),
        quilt_points: points_inside(&quilt, 8, 10),
        infant_points: points_inside(&infant, 8, 4),
        head: mask(&o, "mask/head"),
        head_points,
        infant,
        quilt,
        rgb: o.rgb,
        depth: o.depth,
    }
}

fn render_all(seeds: std::ops::Range<u64>) -> Vec<Frame> {
    let jobs: Vec<(&str, u64)> = tuck_sim::scenario::names()
        .into_iter()
        .flat_map(|n| seeds.clone().map(move |s| (n, s)))
        .collect();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let chunk = jobs.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || part.iter().map(|&(n, s)| render(n, s)).collect::<Vec<_>>())
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    })
}

fn frames() -> &'static [Frame] {
    static FRAMES: OnceLock<Vec<Frame>> = OnceLock::new();
    let seeds = if cfg!(debug_assertions) { 0..1 } else { 0..3 };
    FRAMES.get_or_init(|| render_all(seeds))
}

fn scenario_of(name: &str) -> &str {
    name.split('/').next().unwrap_or(name)
}

fn iou(a: &Mask, b: &Mask) -> f32 {
    let both = a
        .data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| **x == 1 && **y == 1);
    let either = a
        .data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| **x == 1 || **y == 1);
    both.count() as f32 / either.count().max(1) as f32
}

/// Share of `part`'s pixels inside `m`.
fn coverage(m: &Mask, part: &Mask) -> f32 {
    let inside = m
        .data
        .iter()
        .zip(&part.data)
        .filter(|(x, y)| **x == 1 && **y == 1);
    inside.count() as f32 / part.data.iter().filter(|&&p| p == 1).count().max(1) as f32
}

fn infant_prompt(f: &Frame) -> Prompt {
    Prompt {
        positive: f.head_points.clone(),
        negative: vec![],
    }
}

fn quilt_prompt(f: &Frame) -> Prompt {
    Prompt {
        positive: f.quilt_points.clone(),
        negative: f.infant_points.clone(),
    }
}

/// Segments every frame with `prompt`, scores against `truth`, prints the scores and the time per frame;
/// returns (mean, min) IoU.
fn sweep(
    label: &str,
    frames: &[Frame],
    with_depth: bool,
    prompt: impl Fn(&Frame) -> Prompt,
    truth: impl Fn(&Frame) -> &Mask,
) -> (f32, f32) {
    let params = SegmentParams::default();
    let mut scores = Vec::new();
    let mut ms = Vec::new();
    for f in frames {
        let started = Instant::now();
        let m = segment(&f.rgb, with_depth.then_some(&f.depth), &prompt(f), &params).unwrap();
        ms.push(started.elapsed().as_secs_f64() * 1e3);
        let score = iou(&m, truth(f));
        if std::env::var_os("SEGMENT_EACH").is_some() {
            eprintln!("{label:>14} {:>22}: IoU {score:.3}", f.name);
        }
        scores.push(score);
    }
    // Per scenario (frames are named scenario/seed).
    let mut scenarios: Vec<&str> = frames.iter().map(|f| scenario_of(&f.name)).collect();
    scenarios.dedup();
    for scenario in scenarios {
        let of: Vec<f32> = frames
            .iter()
            .zip(&scores)
            .filter(|(f, _)| scenario_of(&f.name) == scenario)
            .map(|(_, &s)| s)
            .collect();
        eprintln!(
            "{label:>14} {scenario:>20}: mean {:.3} min {:.3} ({} seeds)",
            of.iter().sum::<f32>() / of.len() as f32,
            of.iter().copied().fold(1.0, f32::min),
            of.len()
        );
    }
    let mean = scores.iter().sum::<f32>() / scores.len() as f32;
    let min = scores.iter().copied().fold(1.0, f32::min);
    let mean_ms = ms.iter().sum::<f64>() / ms.len() as f64;
    let max_ms = ms.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "{label}: IoU mean {mean:.3} min {min:.3} over {} frames; {mean_ms:.0} ms per frame (max {max_ms:.0})",
        scores.len()
    );
    (mean, min)
}

#[test]
fn the_whole_infant_comes_from_points_on_its_head() {
    let (mean, min) = sweep("infant", frames(), true, infant_prompt, |f| &f.infant);
    // Measured over seeds 0..8: mean 0.993, min 0.957.
    assert!(mean >= 0.97 && min >= 0.9, "mean {mean} min {min}");
}

#[test]
fn the_quilt_comes_from_points_on_it_and_on_the_infant() {
    let (mean, min) = sweep("quilt", frames(), true, quilt_prompt, |f| &f.quilt);
    // Measured over seeds 0..8: mean 0.997, min 0.955.
    assert!(mean >= 0.97 && min >= 0.9, "mean {mean} min {min}");
}

#[test]
fn without_depth_the_quilt_is_found_and_the_infant_mask_keeps_the_head() {
    let frames = frames();
    let (mean, min) = sweep("quilt no depth", frames, false, quilt_prompt, |f| &f.quilt);
    // Measured over seeds 0..3: mean 0.964, min 0.728.
    assert!(mean >= 0.9 && min >= 0.6, "mean {mean} min {min}");
    // From the head alone, colour cannot tell the quilt from the sleepsuit everywhere (mean IoU about
    // 0.5): only the head itself is asserted.
    let params = SegmentParams::default();
    for f in frames {
        let m = segment(&f.rgb, None, &infant_prompt(f), &params).unwrap();
        let head = coverage(&m, &f.head);
        assert!(head >= 0.9, "{}: head coverage {head}", f.name);
    }
}

/// Every 13th reading broken (NaN, ∞, 0, negative, in turn).
fn corrupted(depth: &DepthImage) -> DepthImage {
    let broken = [f32::NAN, f32::INFINITY, 0.0, -1.0];
    let mut d = depth.clone();
    for (k, v) in d.data.iter_mut().enumerate() {
        if k % 13 == 0 {
            *v = broken[(k / 13) % broken.len()];
        }
    }
    d
}

#[test]
fn broken_depth_readings_are_skipped() {
    let params = SegmentParams::default();
    for f in frames().iter().step_by(4) {
        let depth = corrupted(&f.depth);
        let infant = segment(&f.rgb, Some(&depth), &infant_prompt(f), &params).unwrap();
        let quilt = segment(&f.rgb, Some(&depth), &quilt_prompt(f), &params).unwrap();
        let (i, q) = (iou(&infant, &f.infant), iou(&quilt, &f.quilt));
        assert!(i >= 0.85 && q >= 0.85, "{}: infant {i} quilt {q}", f.name);
    }
    // No valid reading at all is the same as no depth image.
    let f = &frames()[0];
    let none = DepthImage {
        data: vec![f32::NAN; f.depth.data.len()],
        ..f.depth.clone()
    };
    assert_eq!(
        segment(&f.rgb, Some(&none), &quilt_prompt(f), &params).unwrap(),
        segment(&f.rgb, None, &quilt_prompt(f), &params).unwrap()
    );
}

#[test]
fn the_mattress_is_the_support_plane() {
    let f = &frames()[0];
    let plane = support_plane(&f.depth, 0.003).unwrap();
    // The sim's camera is about 1.3 m above the mattress, looking down (tilted by a degree or two, so
    // the mattress's depth varies across the image): the plane meets the mattress in the corners.
    let (w, h) = (f.depth.width as usize, f.depth.height as usize);
    for (u, v) in [(5, 5), (w - 6, 5), (5, h - 6), (w - 6, h - 6)] {
        let z = plane.depth_at(u as f32 + 0.5, v as f32 + 0.5).unwrap();
        let seen = f.depth.data[v * w + u];
        assert!(
            (z - seen).abs() < 1e-3,
            "plane {z}, depth {seen} at ({u}, {v})"
        );
        assert!((1.25..1.35).contains(&z), "{z} at ({u}, {v})");
    }
    let empty = DepthImage {
        width: 0,
        height: 0,
        data: vec![],
    };
    assert!(support_plane(&empty, 0.003).is_none());
}

#[test]
fn the_same_input_gives_the_same_mask() {
    let params = SegmentParams::default();
    let f = &frames()[frames().len() - 1];
    let first = segment(&f.rgb, Some(&f.depth), &quilt_prompt(f), &params).unwrap();
    let _other = segment(&f.rgb, Some(&f.depth), &infant_prompt(f), &params).unwrap();
    let again = segment(&f.rgb, Some(&f.depth), &quilt_prompt(f), &params).unwrap();
    assert_eq!(first, again);
}

#[test]
fn points_outside_the_image_are_ignored() {
    let params = SegmentParams::default();
    let f = &frames()[0];
    let mut prompt = infant_prompt(f);
    let plain = segment(&f.rgb, Some(&f.depth), &prompt, &params).unwrap();
    prompt
        .positive
        .extend([[-1.0, 5.0], [640.0, 10.0], [f32::NAN, 3.0], [5.0, 1e9]]);
    prompt
        .negative
        .extend([[700.0, 700.0], [f32::INFINITY, 0.0]]);
    assert_eq!(
        segment(&f.rgb, Some(&f.depth), &prompt, &params).unwrap(),
        plain
    );
}

fn image(width: u32, height: u32, fill: impl Fn(u32, u32) -> [u8; 3]) -> RgbImage {
    let data = (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .flat_map(|(x, y)| fill(x, y))
        .collect();
    RgbImage {
        width,
        height,
        data,
    }
}

#[test]
fn malformed_input_is_an_error() {
    let params = SegmentParams::default();
    let rgb = image(4, 3, |_, _| [10, 20, 30]);
    let inside = Prompt {
        positive: vec![[1.0, 1.0]],
        negative: vec![],
    };
    let empty = RgbImage {
        width: 0,
        height: 3,
        data: vec![],
    };
    assert!(matches!(
        segment(&empty, None, &inside, &params),
        Err(SegmentError::EmptyImage { .. })
    ));
    let short = RgbImage {
        data: vec![0; 35],
        ..rgb.clone()
    };
    assert!(matches!(
        segment(&short, None, &inside, &params),
        Err(SegmentError::BadBuffer { what: "rgb", .. })
    ));
    let depth = |w: u32, h: u32, len: usize| DepthImage {
        width: w,
        height: h,
        data: vec![1.0; len],
    };
    assert!(matches!(
        segment(&rgb, Some(&depth(3, 4, 12)), &inside, &params),
        Err(SegmentError::SizeMismatch { .. })
    ));
    assert!(matches!(
        segment(&rgb, Some(&depth(4, 3, 11)), &inside, &params),
        Err(SegmentError::BadBuffer { what: "depth", .. })
    ));
    let outside = Prompt {
        positive: vec![[4.0, 0.0], [-0.5, 1.0], [f32::NAN, 1.0]],
        negative: vec![[1.0, 1.0]],
    };
    assert!(matches!(
        segment(&rgb, None, &outside, &params),
        Err(SegmentError::NoPositivePoint { .. })
    ));
    let bad = SegmentParams {
        min_height_m: f32::NAN,
        ..SegmentParams::default()
    };
    let e = segment(&rgb, None, &inside, &bad).unwrap_err();
    assert!(e.to_string().contains("min_height_m"), "{e}");
}

#[test]
fn odd_and_tiny_images_never_panic() {
    let params = SegmentParams::default();
    for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 3), (97, 61), (641, 5)] {
        // A noisy picture and a depth image full of holes and junk.
        let rgb = image(w, h, |x, y| {
            let v = (x.wrapping_mul(7919) ^ y.wrapping_mul(104_729)) % 251;
            [v as u8, (v * 3 % 251) as u8, (255 - v) as u8]
        });
        let junk = [1.0, f32::NAN, 0.9, -2.0, f32::INFINITY, 0.0, 1.1];
        let depth = DepthImage {
            width: w,
            height: h,
            data: (0..(w * h) as usize)
                .map(|k| junk[k % junk.len()])
                .collect(),
        };
        let prompt = Prompt {
            positive: vec![[w as f32 / 2.0, h as f32 / 2.0]],
            negative: vec![[0.0, 0.0]],
        };
        for d in [None, Some(&depth)] {
            let m = segment(&rgb, d, &prompt, &params).unwrap();
            assert_eq!((m.width, m.height, m.data.len()), (w, h, (w * h) as usize));
            assert!(m.data.iter().all(|&v| v <= 1));
            // The positive point is always part of the object.
            assert_eq!(m.data[(h / 2 * w + w / 2) as usize], 1);
        }
    }
}

/// A larger sweep for the record (16 seeds per scenario, with and without depth); slow, so not run by
/// default: `cargo test --release -- --ignored --nocapture wide_sweep`.
#[test]
#[ignore]
fn wide_sweep() {
    let frames = render_all(0..16);
    sweep("infant", &frames, true, infant_prompt, |f| &f.infant);
    sweep("quilt", &frames, true, quilt_prompt, |f| &f.quilt);
    sweep("infant rgb", &frames, false, infant_prompt, |f| &f.infant);
    sweep("quilt rgb", &frames, false, quilt_prompt, |f| &f.quilt);
}
