//! Ground truth read off the simulated world: the quilt's height map and the paper's 64×64 level grid, per-part
//! coverage from above and the paper's score, and COCO-WholeBody keypoints with visibility.

use crate::body::{Body, Part, PARTS};
use crate::cloth::Cloth;
use crate::math::*;
use crate::render::{self, Frame};
use std::collections::BTreeMap;
use tuck_api::{Camera, Grid, Keypoint, Keypoints, Workspace, GRID_LEVELS, GRID_SIZE};

/// Height of one grid level, metres (tuck-api's [`tuck_api::GRID_LEVEL_M`]).
pub const LEVEL_HEIGHT_M: f32 = tuck_api::GRID_LEVEL_M as f32;

/// The highest quilt surface over each cell of a `res`×`res` raster of the workspace (sampled at cell
/// centres, top-down); `f32::NEG_INFINITY` where there is no quilt.
pub fn quilt_height_map(cloth: &Cloth, ws: &Workspace, res: usize) -> Vec<f32> {
    let mut top = vec![f32::NEG_INFINITY; res * res];
    let cell = ws.size as f32 / res as f32;
    let x0 = ws.center_x as f32 - ws.size as f32 / 2.0;
    let y1 = ws.center_y as f32 + ws.size as f32 / 2.0;
    // Continuous raster coordinates: column from x, row from y (row 0 at +y).
    let to_raster = |p: V3| [(p[0] - x0) / cell - 0.5, (y1 - p[1]) / cell - 0.5, p[2]];
    for tri in cloth.triangles() {
        let [a, b, c] = tri.map(|k| to_raster(cloth.pos[k as usize]));
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        if area.abs() < 1e-12 {
            continue;
        }
        let lo_c = a[0].min(b[0]).min(c[0]).ceil().max(0.0) as usize;
        let hi_c = (a[0].max(b[0]).max(c[0]).floor() as isize).min(res as isize - 1);
        let lo_r = a[1].min(b[1]).min(c[1]).ceil().max(0.0) as usize;
        let hi_r = (a[1].max(b[1]).max(c[1]).floor() as isize).min(res as isize - 1);
        if hi_c < 0 || hi_r < 0 {
            continue;
        }
        for r in lo_r..=hi_r as usize {
            for col in lo_c..=hi_c as usize {
                let (px, py) = (col as f32, r as f32);
                let w0 = ((b[0] - px) * (c[1] - py) - (c[0] - px) * (b[1] - py)) / area;
                let w1 = ((c[0] - px) * (a[1] - py) - (a[0] - px) * (c[1] - py)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < -1e-6 || w1 < -1e-6 || w2 < -1e-6 {
                    continue;
                }
                let z = w0 * a[2] + w1 * b[2] + w2 * c[2];
                let slot = &mut top[r * res + col];
                *slot = slot.max(z);
            }
        }
    }
    top
}

/// The paper's S^depth: levels 0..=31 per cell, 0 where there is no quilt.
pub fn level_grid(cloth: &Cloth, ws: &Workspace) -> Grid {
    let heights = quilt_height_map(cloth, ws, GRID_SIZE);
    Grid {
        levels: heights.iter().map(|&z| level_of(z)).collect(),
    }
}

/// The level of a quilt surface at height `z` (metres above the mattress).
pub fn level_of(z: f32) -> u8 {
    if z == f32::NEG_INFINITY {
        0
    } else {
        ((z / LEVEL_HEIGHT_M).round() as i64).clamp(1, i64::from(GRID_LEVELS) - 1) as u8
    }
}

/// How the quilt covers the infant.
#[derive(Clone, Debug, PartialEq)]
pub struct Coverage {
    /// Fraction of each part's top surface with quilt above it.
    pub parts: BTreeMap<Part, f32>,
    /// Any quilt over the face.
    pub face_covered: bool,
    /// The paper's score, 0..=100 (0 whenever the face is covered).
    pub score: f32,
}

/// A part counts as covered once this share of its top surface is under the quilt (a sliver of skin at an
/// edge does not make an infant cold).
pub const COVERED_FRACTION: f32 = 0.9;

/// Each part's top surface is sampled on this many rings along it, of this many points around.
pub const SAMPLES_ALONG: usize = 8;
pub const SAMPLES_AROUND: usize = 8;

/// Raster resolution of the coverage check over the workspace (3.5 mm cells for a 0.9 m workspace).
const COVERAGE_RES: usize = 256;

/// The quilt seen from above over the workspace: whether it lies over a point.
pub struct Overhead {
    heights: Vec<f32>,
    cell: f32,
    x0: f32,
    y1: f32,
}

impl Overhead {
    pub fn new(cloth: &Cloth, ws: &Workspace) -> Overhead {
        Overhead {
            heights: quilt_height_map(cloth, ws, COVERAGE_RES),
            cell: ws.size as f32 / COVERAGE_RES as f32,
            x0: ws.center_x as f32 - ws.size as f32 / 2.0,
            y1: ws.center_y as f32 + ws.size as f32 / 2.0,
        }
    }

    /// Whether quilt lies above `p` (outside the workspace: no).
    pub fn covers(&self, p: V3) -> bool {
        let col = ((p[0] - self.x0) / self.cell).floor();
        let row = ((self.y1 - p[1]) / self.cell).floor();
        if col < 0.0 || row < 0.0 || col >= COVERAGE_RES as f32 || row >= COVERAGE_RES as f32 {
            return false;
        }
        self.heights[row as usize * COVERAGE_RES + col as usize] > p[2]
    }
}

pub fn coverage(cloth: &Cloth, body: &Body, ws: &Workspace) -> Coverage {
    let overhead = Overhead::new(cloth, ws);
    let covered = |p: V3| overhead.covers(p);
    let mut parts = BTreeMap::new();
    let mut face_covered = false;
    for &part in &PARTS {
        let shape = body.shape(part);
        let samples = shape.top_samples(SAMPLES_ALONG, SAMPLES_AROUND);
        let fraction =
            samples.iter().filter(|&&p| covered(p)).count() as f32 / samples.len().max(1) as f32;
        parts.insert(part, fraction);
        if part == Part::Head {
            // The face is the upward-facing cap of the head (the infant lies on its back).
            let (_, top) = shape.aabb();
            face_covered = samples
                .iter()
                .filter(|p| p[2] > top[2] - 0.03)
                .any(|&p| covered(p));
        }
    }
    let score = if face_covered {
        0.0
    } else {
        100.0
            * PARTS
                .iter()
                .map(|p| p.score_weight() * (parts[p] / COVERED_FRACTION).min(1.0))
                .sum::<f32>()
    };
    Coverage {
        parts,
        face_covered,
        score: (score * 10.0).round() / 10.0,
    }
}

/// COCO-WholeBody keypoints in image pixels. A point is visible (score 1) when the surface the camera sees at
/// its pixel is the body, within 1.5 cm in front of the point; hidden points (under the quilt) keep their
/// position with score 0.2, as a detector's low-confidence guess would. Indices the body does not define have
/// score 0.
pub fn keypoints(body: &Body, camera: &Camera, frame: &Frame) -> Keypoints {
    let mut points = Keypoints::unseen().points;
    for &(index, p) in &body.skeleton.points {
        let Some([u, v, depth]) = render::project(camera, p) else {
            continue;
        };
        let (col, row) = (u.floor() as i64, v.floor() as i64);
        let inside =
            col >= 0 && row >= 0 && (col as u32) < frame.width && (row as u32) < frame.height;
        let visible = inside && {
            let k = row as usize * frame.width as usize + col as usize;
            frame.instance[k] >= 2 && frame.depth[k] > depth - 0.015
        };
        points[index] = Keypoint {
            x: u,
            y: v,
            score: if visible { 1.0 } else { 0.2 },
        };
    }
    Keypoints { points }
}
