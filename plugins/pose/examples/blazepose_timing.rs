//! Times `BlazePose::detect` on a PNG (default: the test photograph):
//!
//!     cargo run --release -p tuck-pose --example blazepose_timing [-- image.png [runs]]
//!
//! Prints the first call (session warm-up included) and the median and fastest of the rest,
//! then the keypoints of the last call that have a score.

use std::time::{Duration, Instant};

use tuck_api::RgbImage;
use tuck_pose::BlazePose;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/astronaut.png").to_string()
    });
    let runs: usize = args.next().map_or(Ok(20), |r| r.parse())?;
    let rgb = load_rgb_png(&path)?;
    let mut bp = BlazePose::load_default()?;

    let start = Instant::now();
    let mut keypoints = bp.detect(&rgb)?;
    let first = start.elapsed();
    let mut times: Vec<Duration> = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        keypoints = bp.detect(&rgb)?;
        times.push(start.elapsed());
    }
    times.sort();
    println!(
        "{path} ({}×{}): first {first:?}, then over {runs} runs median {:?}, fastest {:?}",
        rgb.width,
        rgb.height,
        times.get(runs / 2).copied().unwrap_or_default(),
        times.first().copied().unwrap_or_default(),
    );
    match keypoints {
        None => println!("no person"),
        Some(k) => {
            for (i, p) in k.points.iter().enumerate().filter(|(_, p)| p.score > 0.0) {
                println!("{i:3}: ({:7.1}, {:7.1}) score {:.3}", p.x, p.y, p.score);
            }
        }
    }
    Ok(())
}

/// An 8-bit RGB or RGBA PNG (alpha dropped); other colour types are refused.
fn load_rgb_png(path: &str) -> Result<RgbImage, Box<dyn std::error::Error>> {
    let mut decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path)?));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info()?;
    let mut buf = vec![0; reader.output_buffer_size().ok_or("image too large")?];
    let info = reader.next_frame(&mut buf)?;
    let pixels = &buf[..info.buffer_size()];
    let data = match info.color_type {
        png::ColorType::Rgb => pixels.to_vec(),
        png::ColorType::Rgba => pixels.chunks(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        other => return Err(format!("{path}: colour type {other:?}, expected RGB").into()),
    };
    Ok(RgbImage {
        width: info.width,
        height: info.height,
        data,
    })
}
