//! PNG pictures for people to look at: the RGB image, colour-mapped depth, instance ids and elevation grids.

use super::material::hsv;
use super::raster::Frame;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::Path;

/// Pixels per grid cell side in [`write_grid_png`].
const GRID_CELL_PX: usize = 8;

/// Writes the frame's RGB image.
pub fn write_rgb_png(path: &Path, frame: &Frame) -> io::Result<()> {
    check_len(frame.rgb.len(), frame_pixels(frame) * 3, "rgb")?;
    write_rgb8(path, frame.width, frame.height, &frame.rgb)
}

/// Writes depth colour-mapped (turbo) over the frame's own depth range (near red, far blue), black
/// where nothing was hit.
pub fn write_depth_png(path: &Path, frame: &Frame) -> io::Result<()> {
    check_len(frame.depth.len(), frame_pixels(frame), "depth")?;
    let hits = || {
        frame
            .depth
            .iter()
            .copied()
            .filter(|d| *d > 0.0 && d.is_finite())
    };
    let near = hits().fold(f32::INFINITY, f32::min);
    let far = hits().fold(f32::NEG_INFINITY, f32::max);
    let span = far - near;
    let mut rgb = Vec::with_capacity(frame.depth.len() * 3);
    for &d in &frame.depth {
        if d > 0.0 && d.is_finite() {
            let t = if span > 0.0 { (far - d) / span } else { 0.5 };
            rgb.extend_from_slice(&colour_scale(t));
        } else {
            rgb.extend_from_slice(&[0, 0, 0]);
        }
    }
    write_rgb8(path, frame.width, frame.height, &rgb)
}

/// Writes the instance buffer with a distinct colour per id, black for 0.
pub fn write_instance_png(path: &Path, frame: &Frame) -> io::Result<()> {
    check_len(frame.instance.len(), frame_pixels(frame), "instance")?;
    let palette: Vec<[u8; 3]> = (0..=255u8).map(instance_colour).collect();
    let rgb: Vec<u8> = frame
        .instance
        .iter()
        .flat_map(|&id| palette[id as usize])
        .collect();
    write_rgb8(path, frame.width, frame.height, &rgb)
}

/// Writes a `side`×`side` elevation grid (row-major, row 0 at the top of the picture), levels
/// colour-mapped with turbo over 0..=`max_level`, each cell drawn as 8×8 pixels.
pub fn write_grid_png(path: &Path, levels: &[u8], side: usize, max_level: u8) -> io::Result<()> {
    check_len(levels.len(), side * side, "levels")?;
    let px = side * GRID_CELL_PX;
    let dimension = u32::try_from(px)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "grid too large for a PNG"))?;
    let top = f32::from(max_level.max(1));
    let mut rgb = Vec::with_capacity(px * px * 3);
    for row in 0..px {
        let cells = &levels[(row / GRID_CELL_PX) * side..][..side];
        for &level in cells {
            // Level 0 means no quilt: black, so a single flat layer (level 1) stands out from bare mattress.
            let colour = if level == 0 {
                [0, 0, 0]
            } else {
                colour_scale(f32::from(level.min(max_level)) / top)
            };
            for _ in 0..GRID_CELL_PX {
                rgb.extend_from_slice(&colour);
            }
        }
    }
    write_rgb8(path, dimension, dimension, &rgb)
}

fn frame_pixels(frame: &Frame) -> usize {
    frame.width as usize * frame.height as usize
}

fn check_len(actual: usize, expected: usize, what: &str) -> io::Result<()> {
    if actual == expected {
        Ok(())
    } else {
        Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{what} has {actual} entries, expected {expected}"),
        ))
    }
}

fn write_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> io::Result<()> {
    let file = BufWriter::new(File::create(path)?);
    let mut encoder = png::Encoder::new(file, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(io::Error::other)?;
    writer.write_image_data(rgb).map_err(io::Error::other)?;
    writer.finish().map_err(io::Error::other)
}

/// Golden-ratio hue steps keep consecutive ids far apart in colour.
fn instance_colour(id: u8) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let value = if id.is_multiple_of(2) { 0.8 } else { 1.0 };
    hsv(f32::from(id) * 0.618_034, 0.75, value).map(|c| (c * 255.0).round() as u8)
}

/// Turbo without its darkest blue end, so the lowest value never looks like the black "no data".
fn colour_scale(t: f32) -> [u8; 3] {
    turbo(0.15 + 0.85 * t)
}

/// Google's polynomial approximation of the turbo colour map, `t` in 0..1 (clamped).
fn turbo(t: f32) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let poly = |c: [f32; 6]| c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
    let r = poly([
        0.135_721_4,
        4.615_392_6,
        -42.660_324,
        132.131_08,
        -152.942_4,
        59.286_38,
    ]);
    let g = poly([
        0.091_402_61,
        2.194_188_4,
        4.842_966_6,
        -14.185_033,
        4.277_298_6,
        2.829_566,
    ]);
    let b = poly([
        0.106_673_3,
        12.641_946,
        -60.582_047,
        110.362_77,
        -89.903_11,
        27.348_25,
    ]);
    [r, g, b].map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}
