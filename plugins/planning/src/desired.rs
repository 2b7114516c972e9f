//! The desired grid: the quilt spread flat over the infant, from just below the neck to past the feet, as
//! wide as the quilt, following the body's axis. Over the body the quilt lies on it (the infant's surface
//! level plus one for the cloth); beside it, flat on the mattress (level 1). The camera sees only the
//! uncovered body, so where the quilt already lies inside the region its own level is taken as the goal
//! there: without that, a covered leg would look like bare mattress (goal 1) and the objective would reward
//! pulling the quilt off it — measured: every planner, the oracle too, lowered the true score in half the
//! episodes.

use tuck_api::{LevelMap, GRID_SIZE};

/// The body's axis in grid cells (x = column, y = row).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyAxis {
    /// Midpoint of the shoulders.
    pub shoulders: [f64; 2],
    /// Unit direction toward the feet.
    pub feet: [f64; 2],
}

/// The region the quilt should cover and the levels it should have there.
///
/// `infant_levels`: the infant's surface level per cell (0 where no infant), `start_cells`: how far above
/// the shoulder line (toward the head) the region begins — negative starts below it, which keeps the
/// quilt's top edge off the chin; `length_cells`, `width_cells`: the quilt's size.
pub fn desired_grid(
    axis: &BodyAxis,
    infant_levels: &[u8],
    quilt_levels: &[u8],
    start_cells: f64,
    length_cells: f64,
    width_cells: f64,
) -> LevelMap {
    let mut out = vec![0.0; GRID_SIZE * GRID_SIZE];
    for row in 0..GRID_SIZE {
        for col in 0..GRID_SIZE {
            let d = [
                col as f64 - axis.shoulders[0],
                row as f64 - axis.shoulders[1],
            ];
            let along = d[0] * axis.feet[0] + d[1] * axis.feet[1];
            let across = -d[0] * axis.feet[1] + d[1] * axis.feet[0];
            if along >= -start_cells
                && along <= length_cells - start_cells
                && across.abs() <= width_cells / 2.0
            {
                let k = row * GRID_SIZE + col;
                let body = infant_levels.get(k).copied().unwrap_or(0);
                let over = if body > 0 { f32::from(body) + 1.0 } else { 1.0 };
                let quilt = f32::from(quilt_levels.get(k).copied().unwrap_or(0));
                out[k] = over.max(quilt);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_region_starts_at_the_shoulders_and_follows_the_axis() {
        let axis = BodyAxis {
            shoulders: [32.0, 10.0],
            feet: [0.0, 1.0],
        };
        let mut infant = vec![0u8; GRID_SIZE * GRID_SIZE];
        infant[20 * GRID_SIZE + 32] = 12;
        let mut quilt = vec![0u8; GRID_SIZE * GRID_SIZE];
        quilt[30 * GRID_SIZE + 30] = 9;
        let d = desired_grid(&axis, &infant, &quilt, -1.0, 40.0, 20.0);
        assert_eq!(
            d[30 * GRID_SIZE + 30],
            9.0,
            "the quilt over a hidden leg is already where it should be"
        );
        assert_eq!(
            d[9 * GRID_SIZE + 32],
            0.0,
            "above the shoulders: the head stays bare"
        );
        assert_eq!(d[11 * GRID_SIZE + 32], 1.0);
        assert_eq!(d[20 * GRID_SIZE + 32], 13.0, "over the body: on it");
        assert_eq!(d[20 * GRID_SIZE + 50], 0.0, "beside the quilt's width");
        assert_eq!(d[52 * GRID_SIZE + 32], 0.0, "past the quilt's length");
    }
}
