//! The body parts the quilt should cover, as grid cells, from the keypoints — and the score a predicted grid
//! would give them. The paper scores a result 100 when only the head is exposed; the squared difference to
//! a desired grid (its eq. 5) is a stand-in for that, and a poor one: measured on the simulator, a greedy
//! search scored with the true score reaches 98.5–99.9 in one pick-and-place from the `none` scenario's
//! start, while every planner minimising eq. 5 (the simulator itself as the model, too) stopped at 75–94
//! in three. So the objective is the score itself, estimated from what the camera sees: each part a
//! capsule between its keypoints (the torso the quadrilateral of shoulders and hips), a cell covered when
//! the predicted quilt lies on it.

use tuck_api::{CoverPart, GRID_SIZE};
use tuck_scene::geometry::segment_distance2;

/// A part counts as covered from this share of its cells on (the simulator's score uses the same).
pub const COVERED_FRACTION: f32 = 0.9;

/// How a part is drawn: keypoint segments (COCO-WholeBody indices), their half-width, and the part's
/// share of the score (the simulator's weights: roughly each part's share of the top surface, the torso
/// counted heavier).
struct PartShape {
    name: &'static str,
    segments: &'static [(usize, usize)],
    radius_m: f64,
    weight: f32,
}

const LIMB_PARTS: &[PartShape] = &[
    PartShape {
        name: "left_upper_arm",
        segments: &[(5, 7)],
        radius_m: 0.025,
        weight: 0.05,
    },
    PartShape {
        name: "right_upper_arm",
        segments: &[(6, 8)],
        radius_m: 0.025,
        weight: 0.05,
    },
    PartShape {
        name: "left_forearm",
        segments: &[(7, 9)],
        radius_m: 0.022,
        weight: 0.04,
    },
    PartShape {
        name: "right_forearm",
        segments: &[(8, 10)],
        radius_m: 0.022,
        weight: 0.04,
    },
    PartShape {
        name: "left_hand",
        segments: &[(9, 100)],
        radius_m: 0.02,
        weight: 0.02,
    },
    PartShape {
        name: "right_hand",
        segments: &[(10, 121)],
        radius_m: 0.02,
        weight: 0.02,
    },
    PartShape {
        name: "left_thigh",
        segments: &[(11, 13)],
        radius_m: 0.035,
        weight: 0.08,
    },
    PartShape {
        name: "right_thigh",
        segments: &[(12, 14)],
        radius_m: 0.035,
        weight: 0.08,
    },
    PartShape {
        name: "left_shin",
        segments: &[(13, 15)],
        radius_m: 0.028,
        weight: 0.06,
    },
    PartShape {
        name: "right_shin",
        segments: &[(14, 16)],
        radius_m: 0.028,
        weight: 0.06,
    },
    PartShape {
        name: "left_foot",
        segments: &[(15, 17), (15, 19)],
        radius_m: 0.02,
        weight: 0.03,
    },
    PartShape {
        name: "right_foot",
        segments: &[(16, 20), (16, 22)],
        radius_m: 0.02,
        weight: 0.03,
    },
];
const TORSO_WEIGHT: f32 = 0.44;
/// How far the chest reaches above the shoulder joints, as a share of the shoulders-to-hips length (an
/// infant's, and the simulator's: 5.5 cm over 22.5 cm).
const CHEST_ABOVE_SHOULDERS: f64 = 0.2;
/// Shoulders and hips, in order around the torso.
const TORSO: [usize; 4] = [5, 6, 12, 11];

/// The parts, from keypoints already in grid coordinates (`at(k)`: column, row; `None` when unknown), with
/// `cell_m` metres per cell and `covered_levels` the level of a quilt covering each cell (at least 1 is
/// used). Cells in `exclude` (the face) are left out; a part with no cell is dropped and the weights of
/// the rest renormalised, so they always sum to 1.
pub fn cover_parts(
    at: impl Fn(usize) -> Option<[f64; 2]>,
    cell_m: f64,
    covered_levels: &[f32],
    exclude: &[usize],
) -> Vec<CoverPart> {
    let levels_of = |cells: &[usize]| -> Vec<f32> {
        cells
            .iter()
            .map(|&c| covered_levels.get(c).copied().unwrap_or(1.0).max(1.0))
            .collect()
    };
    let mut parts = Vec::new();
    let keep = |cells: Vec<usize>| -> Vec<usize> {
        cells.into_iter().filter(|c| !exclude.contains(c)).collect()
    };
    if let Some(corners) = TORSO.iter().map(|&k| at(k)).collect::<Option<Vec<_>>>() {
        // The shoulder keypoints are the joints; the chest goes on above them toward the neck.
        let (ls, rs, rh, lh) = (corners[0], corners[1], corners[2], corners[3]);
        let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let (top, bottom) = (mid(ls, rs), mid(lh, rh));
        let up = [
            (top[0] - bottom[0]) * CHEST_ABOVE_SHOULDERS,
            (top[1] - bottom[1]) * CHEST_ABOVE_SHOULDERS,
        ];
        let raise = |p: [f64; 2]| [p[0] + up[0], p[1] + up[1]];
        let outline = [raise(ls), raise(rs), rs, rh, lh, ls];
        let cells = keep(polygon_cells(&outline));
        if !cells.is_empty() {
            parts.push(CoverPart {
                name: "torso".into(),
                weight: TORSO_WEIGHT,
                levels: levels_of(&cells),
                cells,
            });
        }
    }
    for shape in LIMB_PARTS {
        let segments: Vec<([f64; 2], [f64; 2])> = shape
            .segments
            .iter()
            .filter_map(|&(a, b)| Some((at(a)?, at(b)?)))
            .collect();
        if segments.is_empty() {
            continue;
        }
        let cells = keep(capsule_cells(&segments, shape.radius_m / cell_m));
        if !cells.is_empty() {
            parts.push(CoverPart {
                name: shape.name.into(),
                weight: shape.weight,
                levels: levels_of(&cells),
                cells,
            });
        }
    }
    let total: f32 = parts.iter().map(|p| p.weight).sum();
    if total > 0.0 {
        for p in &mut parts {
            p.weight /= total;
        }
    }
    parts
}

/// The score (0..=100) a grid would give the parts: a cell counts as far as the quilt there reaches its
/// covering level (none: 0; as high as the body plus the cloth: fully — partly in between, which also
/// gives gradient-based planners a slope), a part fully covered from [`COVERED_FRACTION`] of its cells.
pub fn predicted_score(grid: &[f32], parts: &[CoverPart]) -> f32 {
    100.0
        * parts
            .iter()
            .map(|p| {
                let on: f32 = p
                    .cells
                    .iter()
                    .zip(&p.levels)
                    .map(|(&c, &full)| grid.get(c).map_or(0.0, |l| (l / full).clamp(0.0, 1.0)))
                    .sum();
                let share = on / p.cells.len().max(1) as f32;
                p.weight * (share / COVERED_FRACTION).min(1.0)
            })
            .sum::<f32>()
}

/// The parts a grid leaves short of full marks, with the share covered — for logs.
pub fn uncovered(grid: &[f32], parts: &[CoverPart]) -> Vec<(String, f32)> {
    parts
        .iter()
        .filter_map(|p| {
            let on = p
                .cells
                .iter()
                .zip(&p.levels)
                .filter(|(&c, &full)| grid.get(c).is_some_and(|&l| l >= 0.5 * full))
                .count();
            let share = on as f32 / p.cells.len().max(1) as f32;
            (share < COVERED_FRACTION).then(|| (p.name.clone(), share))
        })
        .collect()
}

fn in_grid(col: i64, row: i64) -> bool {
    (0..GRID_SIZE as i64).contains(&col) && (0..GRID_SIZE as i64).contains(&row)
}

/// Cells whose centre lies within `radius` (cells) of any segment.
fn capsule_cells(segments: &[([f64; 2], [f64; 2])], radius: f64) -> Vec<usize> {
    let mut out = Vec::new();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for (a, b) in segments {
        for p in [a, b] {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
    }
    let r2 = radius * radius;
    for row in (lo[1] - radius).floor() as i64..=(hi[1] + radius).ceil() as i64 {
        for col in (lo[0] - radius).floor() as i64..=(hi[0] + radius).ceil() as i64 {
            if !in_grid(col, row) {
                continue;
            }
            let q = [col as f64 + 0.5, row as f64 + 0.5];
            if segments
                .iter()
                .any(|(a, b)| segment_distance2(q, *a, *b) <= r2)
            {
                out.push(row as usize * GRID_SIZE + col as usize);
            }
        }
    }
    out
}

/// Cells whose centre lies inside the polygon (even–odd rule; corners in order, either direction).
fn polygon_cells(corners: &[[f64; 2]]) -> Vec<usize> {
    let mut out = Vec::new();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in corners {
        for i in 0..2 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    for row in lo[1].floor() as i64..=hi[1].ceil() as i64 {
        for col in lo[0].floor() as i64..=hi[0].ceil() as i64 {
            if !in_grid(col, row) {
                continue;
            }
            let q = [col as f64 + 0.5, row as f64 + 0.5];
            let mut inside = false;
            for i in 0..corners.len() {
                let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
                if (a[1] > q[1]) != (b[1] > q[1])
                    && q[0] < a[0] + (q[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
                {
                    inside = !inside;
                }
            }
            if inside {
                out.push(row as usize * GRID_SIZE + col as usize);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An infant lying along the grid's columns, head at row 10: shoulders row 16, hips 34, knees 44,
    /// ankles 52 (cells of 1.4 cm).
    fn lying(k: usize) -> Option<[f64; 2]> {
        let p = match k {
            5 => [36.0, 16.0],
            6 => [28.0, 16.0],
            7 => [38.0, 24.0],
            8 => [26.0, 24.0],
            9 => [39.0, 31.0],
            10 => [25.0, 31.0],
            100 => [39.5, 34.0],
            121 => [24.5, 34.0],
            11 => [35.0, 34.0],
            12 => [29.0, 34.0],
            13 => [35.0, 44.0],
            14 => [29.0, 44.0],
            15 => [35.0, 52.0],
            16 => [29.0, 52.0],
            17 | 19 => [35.0, 55.0],
            20 | 22 => [29.0, 55.0],
            _ => return None,
        };
        Some(p)
    }

    #[test]
    fn every_part_has_cells_and_the_weights_sum_to_one() {
        let parts = cover_parts(lying, 0.014, &[], &[]);
        assert_eq!(parts.len(), 13, "{parts:?}");
        let total: f32 = parts.iter().map(|p| p.weight).sum();
        assert!((total - 1.0).abs() < 1e-5);
        let torso = parts.iter().find(|p| p.name == "torso").unwrap();
        // Shoulders 28..36 at row 16, hips 29..35 at row 34, the chest up to row 12.4: about 155 cells.
        assert!(
            (130..=180).contains(&torso.cells.len()),
            "{}",
            torso.cells.len()
        );
        assert!(torso.cells.contains(&(25 * GRID_SIZE + 32)));
        assert!(
            torso.cells.contains(&(14 * GRID_SIZE + 32)),
            "the chest above the shoulders"
        );
        assert!(
            !torso.cells.contains(&(11 * GRID_SIZE + 32)),
            "the head is no part"
        );
    }

    #[test]
    fn a_quilt_over_everything_scores_100_and_none_0() {
        let parts = cover_parts(lying, 0.014, &[], &[]);
        assert_eq!(
            predicted_score(&vec![0.0; GRID_SIZE * GRID_SIZE], &parts),
            0.0
        );
        let full = vec![3.0; GRID_SIZE * GRID_SIZE];
        assert!((predicted_score(&full, &parts) - 100.0).abs() < 1e-3);
        assert!(uncovered(&full, &parts).is_empty());
    }

    #[test]
    fn a_quilt_up_to_the_hips_scores_the_legs_only() {
        let parts = cover_parts(lying, 0.014, &[], &[]);
        let mut grid = vec![0.0; GRID_SIZE * GRID_SIZE];
        for row in 36..GRID_SIZE {
            for col in 0..GRID_SIZE {
                grid[row * GRID_SIZE + col] = 2.0;
            }
        }
        let score = predicted_score(&grid, &parts);
        // Shins and feet fully, thighs partly (from row 36 of 34..44): at most legs' 0.34 of the total.
        assert!((18.0..34.0).contains(&score), "{score}");
        let short: Vec<String> = uncovered(&grid, &parts).into_iter().map(|p| p.0).collect();
        assert!(short.contains(&"torso".to_string()));
        assert!(!short.contains(&"left_shin".to_string()));
    }

    #[test]
    fn a_low_blur_over_a_high_body_covers_it_only_partly() {
        let body = vec![12.0; GRID_SIZE * GRID_SIZE];
        let parts = cover_parts(lying, 0.014, &body, &[]);
        assert!(parts.iter().all(|p| p.levels.iter().all(|&l| l == 12.0)));
        let blur = vec![3.0; GRID_SIZE * GRID_SIZE];
        let score = predicted_score(&blur, &parts);
        assert!(
            (score - 100.0 * 0.25 / COVERED_FRACTION).abs() < 0.1,
            "{score}"
        );
        assert_eq!(uncovered(&blur, &parts).len(), parts.len());
        assert!((predicted_score(&body, &parts) - 100.0).abs() < 1e-3);
    }

    #[test]
    fn excluded_cells_and_unknown_keypoints_leave_parts_out() {
        let face: Vec<usize> = (0..GRID_SIZE * GRID_SIZE)
            .filter(|c| c / GRID_SIZE < 30)
            .collect();
        let no_right_hand = |k| if k == 121 { None } else { lying(k) };
        let parts = cover_parts(no_right_hand, 0.014, &[], &face);
        assert!(parts
            .iter()
            .all(|p| p.cells.iter().all(|c| c / GRID_SIZE >= 30)));
        assert!(!parts.iter().any(|p| p.name == "right_hand"));
        assert!(
            !parts.iter().any(|p| p.name.contains("upper_arm")),
            "wholly excluded"
        );
        let total: f32 = parts.iter().map(|p| p.weight).sum();
        assert!((total - 1.0).abs() < 1e-5);
    }
}
