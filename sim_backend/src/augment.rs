//! The 8 symmetries of the square (the dihedral group D4) applied to a level grid and, consistently, to an
//! action in grid coordinates.

use tuck_api::GRID_SIZE;

/// Symmetry k of D4: k = 0..4 rotates by k·90°, k = 4..8 mirrors left–right first.
pub fn transform_cell(k: u8, col: f32, row: f32) -> (f32, f32) {
    let m = (GRID_SIZE - 1) as f32;
    let (c, r) = if k >= 4 { (m - col, row) } else { (col, row) };
    match k % 4 {
        0 => (c, r),
        // 90° clockwise as seen on the image: the top row becomes the right column.
        1 => (m - r, c),
        2 => (m - c, m - r),
        _ => (r, m - c),
    }
}

/// The grid after symmetry `k`.
pub fn transform_grid(k: u8, levels: &[u8]) -> Vec<u8> {
    let n = GRID_SIZE;
    let mut out = vec![0u8; n * n];
    for row in 0..n {
        for col in 0..n {
            let (c, r) = transform_cell(k, col as f32, row as f32);
            out[r as usize * n + c as usize] = levels[row * n + col];
        }
    }
    out
}

/// The action (g_x, g_y, r_x, r_y) — columns and rows — after symmetry `k`.
pub fn transform_action(k: u8, a: [f32; 4]) -> [f32; 4] {
    let (gx, gy) = transform_cell(k, a[0], a[1]);
    let (rx, ry) = transform_cell(k, a[2], a[3]);
    [gx, gy, rx, ry]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eight_symmetries_are_distinct_and_carry_actions_with_the_grid() {
        let n = GRID_SIZE;
        let levels: Vec<u8> = (0..n * n)
            .map(|k| ((k * 7 + k / n * 3) % 31) as u8)
            .collect();
        let action = [5.0f32, 9.0, 40.0, 22.0];
        let mut seen = Vec::new();
        for k in 0..8u8 {
            let g = transform_grid(k, &levels);
            let a = transform_action(k, action);
            // The cell under the grasp and the release carry the same levels after the transform.
            assert_eq!(
                g[a[1] as usize * n + a[0] as usize],
                levels[9 * n + 5],
                "symmetry {k}"
            );
            assert_eq!(
                g[a[3] as usize * n + a[2] as usize],
                levels[22 * n + 40],
                "symmetry {k}"
            );
            let mut sorted = g.clone();
            sorted.sort_unstable();
            let mut original = levels.clone();
            original.sort_unstable();
            assert_eq!(sorted, original, "a permutation of the cells");
            assert!(!seen.contains(&g), "symmetry {k} repeats another");
            seen.push(g);
        }
        assert_eq!(seen[0], levels);
    }

    #[test]
    fn rotating_four_times_is_the_identity() {
        let mut p = (3.0f32, 50.0f32);
        for _ in 0..4 {
            p = transform_cell(1, p.0, p.1);
        }
        assert_eq!(p, (3.0, 50.0));
    }
}
