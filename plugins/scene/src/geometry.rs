//! Camera, bed and grid geometry (nalgebra): pixel + depth → world, world → pixel, and the paper's quilt
//! state grid rebuilt from a depth image and a quilt mask — from perception, never from simulator truth.

use nalgebra::{Matrix4, Point3, Vector4};
use tuck_api::{Camera, DepthImage, Grid, Mask, Workspace, GRID_LEVELS, GRID_LEVEL_M, GRID_SIZE};

fn world_from_camera(camera: &Camera) -> Matrix4<f64> {
    let m = camera.world_from_camera;
    Matrix4::from_fn(|r, c| m[r][c])
}

/// Squared distance from `q` to the segment `a`–`b` (any 2-D units; a point when `a` = `b`).
pub fn segment_distance2(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 {
        (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q[0] - a[0] - ab[0] * t).powi(2) + (q[1] - a[1] - ab[1] * t).powi(2)
}

/// The world point seen at pixel (u, v) — continuous pixel coordinates, so a pixel's centre is (col + ½,
/// row + ½) — at `depth` metres along the optical axis.
pub fn pixel_to_world(camera: &Camera, u: f64, v: f64, depth: f64) -> Point3<f64> {
    let x = (u - camera.cx) * depth / camera.fx;
    let y = (v - camera.cy) * depth / camera.fy;
    let w = world_from_camera(camera) * Vector4::new(x, y, depth, 1.0);
    Point3::new(w.x, w.y, w.z)
}

/// Continuous pixel coordinates and depth of a world point; `None` behind the camera or for a camera pose
/// that cannot be inverted.
pub fn world_to_pixel(camera: &Camera, p: Point3<f64>) -> Option<(f64, f64, f64)> {
    let inv = world_from_camera(camera).try_inverse()?;
    let c = inv * Vector4::new(p.x, p.y, p.z, 1.0);
    (c.z > 1e-9).then(|| {
        (
            camera.fx * c.x / c.z + camera.cx,
            camera.fy * c.y / c.z + camera.cy,
            c.z,
        )
    })
}

/// The quilt's level grid: every quilt-mask pixel with a depth reading is lifted to the world and marks its
/// grid cell with the highest quilt surface seen there (level = height / GRID_LEVEL_M, 1..=31; 0 where no
/// quilt pixel falls). Sizes must agree; depth ≤ 0 or non-finite means no reading.
pub fn grid_from_depth(
    depth: &DepthImage,
    quilt: &Mask,
    camera: &Camera,
    workspace: &Workspace,
) -> Result<Grid, String> {
    let (w, h) = (depth.width as usize, depth.height as usize);
    if depth.data.len() != w * h
        || quilt.width != depth.width
        || quilt.height != depth.height
        || quilt.data.len() != w * h
    {
        return Err(format!(
            "depth {}×{} and quilt mask {}×{} must be the same size with full data",
            depth.width, depth.height, quilt.width, quilt.height
        ));
    }
    let m = world_from_camera(camera);
    let mut top = vec![f64::NEG_INFINITY; GRID_SIZE * GRID_SIZE];
    for row in 0..h {
        for col in 0..w {
            let k = row * w + col;
            let z = f64::from(depth.data[k]);
            if quilt.data[k] == 0 || !z.is_finite() || z <= 0.0 {
                continue;
            }
            let (u, v) = (col as f64 + 0.5, row as f64 + 0.5);
            let p = m * Vector4::new(
                (u - camera.cx) * z / camera.fx,
                (v - camera.cy) * z / camera.fy,
                z,
                1.0,
            );
            let (gc, gr) = workspace.world_to_grid(p.x, p.y);
            let (gc, gr) = (gc.round(), gr.round());
            if gc < 0.0 || gr < 0.0 || gc >= GRID_SIZE as f64 || gr >= GRID_SIZE as f64 {
                continue;
            }
            let cell = &mut top[gr as usize * GRID_SIZE + gc as usize];
            *cell = cell.max(p.z);
        }
    }
    let levels = top
        .iter()
        .map(|&z| {
            if z == f64::NEG_INFINITY {
                0
            } else {
                ((z / GRID_LEVEL_M).round() as i64).clamp(1, i64::from(GRID_LEVELS) - 1) as u8
            }
        })
        .collect();
    Ok(Grid { levels })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            width: 64,
            height: 48,
            fx: 50.0,
            fy: 50.0,
            cx: 32.0,
            cy: 24.0,
            world_from_camera: [
                [1.0, 0.0, 0.0, 0.1],
                [0.0, -1.0, 0.0, -0.2],
                [0.0, 0.0, -1.0, 1.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
        }
    }

    #[test]
    fn pixel_and_world_round_trip() {
        let c = camera();
        let p = pixel_to_world(&c, 40.0, 10.0, 0.8);
        assert!(
            (p.z - 0.2).abs() < 1e-12,
            "1 m camera looking down, 0.8 m away"
        );
        let (u, v, d) = world_to_pixel(&c, p).unwrap();
        assert!((u - 40.0).abs() < 1e-9 && (v - 10.0).abs() < 1e-9 && (d - 0.8).abs() < 1e-12);
        assert!(
            world_to_pixel(&c, Point3::new(0.0, 0.0, 2.0)).is_none(),
            "above the camera"
        );
    }

    #[test]
    fn a_flat_layer_is_level_one_and_mismatched_sizes_are_errors() {
        let c = camera();
        let ws = Workspace {
            center_x: 0.1,
            center_y: -0.2,
            size: 0.9,
        };
        let depth = DepthImage {
            width: 64,
            height: 48,
            data: vec![0.995; 64 * 48],
        };
        let mask = Mask {
            width: 64,
            height: 48,
            data: vec![1; 64 * 48],
        };
        let g = grid_from_depth(&depth, &mask, &c, &ws).unwrap();
        assert!(g.levels.iter().filter(|&&l| l > 0).all(|&l| l == 1));
        assert!(g.levels.iter().filter(|&&l| l > 0).count() > 100);
        let small = Mask {
            width: 8,
            height: 8,
            data: vec![1; 64],
        };
        assert!(grid_from_depth(&depth, &small, &c, &ws).is_err());
    }
}
