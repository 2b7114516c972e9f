//! The paper's pruning (Fig. 6) and the face keep-out, as cell sets the planners sample from.
//!
//! - Grasps: only inside the quilt's contour, F(g) ≤ 0 — a cell the quilt occupies now — and never in the
//!   face keep-out.
//! - Releases: anywhere on the bed except the face keep-out, drawn mostly in whichever quadrant of the
//!   desired region the quilt covers least, so the search spends its samples where coverage is missing.

use tuck_api::{Grid, LevelMap, GRID_SIZE};

/// Cells within `radius_cells` of any of `points` (grid x = column, y = row).
pub fn cells_near(points: &[[f64; 2]], radius_cells: f64) -> Vec<usize> {
    let mut out = Vec::new();
    for row in 0..GRID_SIZE {
        for col in 0..GRID_SIZE {
            let near = points.iter().any(|p| {
                (col as f64 - p[0]).powi(2) + (row as f64 - p[1]).powi(2)
                    <= radius_cells * radius_cells
            });
            if near {
                out.push(row * GRID_SIZE + col);
            }
        }
    }
    out
}

/// Where a grasp may be proposed: quilt cells outside the keep-out.
pub fn grasp_allowed(state: &Grid, keep_out: &[usize]) -> Vec<bool> {
    let mut allowed: Vec<bool> = state.levels.iter().map(|&l| l > 0).collect();
    for &k in keep_out {
        if let Some(a) = allowed.get_mut(k) {
            *a = false;
        }
    }
    allowed
}

/// How much of each quadrant of the desired region (split at its centroid, along the grid axes) the quilt
/// covers now; `None` for an empty region. Order: head-left, head-right, feet-left, feet-right.
pub fn quadrant_coverage(state: &Grid, desired: &LevelMap) -> Option<[f64; 4]> {
    let cells: Vec<(usize, usize)> = (0..GRID_SIZE * GRID_SIZE)
        .filter(|&k| desired[k] > 0.0)
        .map(|k| (k / GRID_SIZE, k % GRID_SIZE))
        .collect();
    if cells.is_empty() {
        return None;
    }
    let n = cells.len() as f64;
    let (mr, mc) = cells.iter().fold((0.0, 0.0), |(r, c), &(row, col)| {
        (r + row as f64 / n, c + col as f64 / n)
    });
    let (mut covered, mut total) = ([0.0f64; 4], [0.0f64; 4]);
    for &(row, col) in &cells {
        let q = usize::from(row as f64 >= mr) * 2 + usize::from(col as f64 >= mc);
        total[q] += 1.0;
        covered[q] += f64::from(u8::from(state.levels[row * GRID_SIZE + col] > 0));
    }
    Some(std::array::from_fn(|q| {
        if total[q] > 0.0 {
            covered[q] / total[q]
        } else {
            1.0
        }
    }))
}

/// Release sampling weights: `boost` in the least-covered quadrant of the desired region, 1 elsewhere in
/// it, `outside` on the rest of the bed, 0 in the keep-out.
pub fn release_weight(
    state: &Grid,
    desired: &LevelMap,
    keep_out: &[usize],
    boost: f32,
    outside: f32,
) -> Vec<f32> {
    let mut w: Vec<f32> = desired
        .iter()
        .map(|&d| if d > 0.0 { 1.0 } else { outside })
        .collect();
    if let Some(cov) = quadrant_coverage(state, desired) {
        let worst = (0..4)
            .min_by(|&a, &b| cov[a].total_cmp(&cov[b]))
            .unwrap_or(0);
        let cells: Vec<usize> = (0..GRID_SIZE * GRID_SIZE)
            .filter(|&k| desired[k] > 0.0)
            .collect();
        let n = cells.len() as f64;
        let (mr, mc) = cells.iter().fold((0.0, 0.0), |(r, c), &k| {
            (
                r + (k / GRID_SIZE) as f64 / n,
                c + (k % GRID_SIZE) as f64 / n,
            )
        });
        for &k in &cells {
            let q = usize::from((k / GRID_SIZE) as f64 >= mr) * 2
                + usize::from((k % GRID_SIZE) as f64 >= mc);
            if q == worst {
                w[k] = boost;
            }
        }
    }
    for &k in keep_out {
        if let Some(x) = w.get_mut(k) {
            *x = 0.0;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grasps_only_on_the_quilt_and_releases_boosted_where_it_is_missing() {
        let mut state = Grid::empty();
        // The quilt covers the top half of the grid.
        for k in 0..GRID_SIZE * GRID_SIZE / 2 {
            state.levels[k] = 2;
        }
        let keep_out = cells_near(&[[10.0, 5.0]], 2.0);
        let g = grasp_allowed(&state, &keep_out);
        assert!(g[0] && !g[5 * GRID_SIZE + 10] && !g[GRID_SIZE * GRID_SIZE - 1]);
        // Desired: everything. The bottom quadrants are uncovered; one of them gets the boost.
        let desired = vec![1.0; GRID_SIZE * GRID_SIZE];
        let cov = quadrant_coverage(&state, &desired).unwrap();
        assert_eq!(cov, [1.0, 1.0, 0.0, 0.0]);
        let w = release_weight(&state, &desired, &keep_out, 3.0, 0.25);
        assert_eq!(w[0], 1.0);
        assert_eq!(w[5 * GRID_SIZE + 10], 0.0);
        assert_eq!(
            w[60 * GRID_SIZE + 5],
            3.0,
            "feet-left is the first least-covered quadrant"
        );
    }
}
