//! Test fixtures: a camera 1.15 m above a flat mattress looking straight down, and quilt masks painted
//! in world coordinates.

use tuck_api::{Camera, DepthImage, Keypoint, Keypoints, Mask, Workspace};

/// World (x, y) → pixel (320 + 520 x / 1.15, 240 − 520 y / 1.15) at mattress height.
pub fn camera() -> Camera {
    Camera {
        width: 640,
        height: 480,
        fx: 520.0,
        fy: 520.0,
        cx: 320.0,
        cy: 240.0,
        world_from_camera: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 1.15],
            [0.0, 0.0, 0.0, 1.0],
        ],
    }
}

/// The bed: 0.9 m square, centred under the camera.
pub fn bed() -> Workspace {
    Workspace {
        center_x: 0.0,
        center_y: 0.0,
        size: 0.9,
    }
}

/// The bare mattress everywhere.
pub fn flat_depth() -> DepthImage {
    DepthImage {
        width: 640,
        height: 480,
        data: vec![1.15; 640 * 480],
    }
}

/// The pixel world (x, y) at mattress height projects to.
pub fn px(x: f64, y: f64) -> (f64, f64) {
    (320.0 + 520.0 * x / 1.15, 240.0 - 520.0 * y / 1.15)
}

/// Quilt over the world rectangles given as (x0, y0, x1, y1).
pub fn quilt(rects: &[(f64, f64, f64, f64)]) -> Mask {
    let mut m = Mask {
        width: 640,
        height: 480,
        data: vec![0; 640 * 480],
    };
    for &(x0, y0, x1, y1) in rects {
        let ((u0, v0), (u1, v1)) = (px(x0, y1), px(x1, y0));
        for v in v0 as usize..v1 as usize {
            for u in u0 as usize..u1 as usize {
                m.data[v * 640 + u] = 1;
            }
        }
    }
    m
}

/// `n` keypoints, unscored but for those given as (index, world x, world y) at mattress height, scored 1.
pub fn keypoints(n: usize, seen: &[(usize, f64, f64)]) -> Keypoints {
    let mut points = vec![
        Keypoint {
            x: 0.0,
            y: 0.0,
            score: 0.0
        };
        n
    ];
    for &(k, x, y) in seen {
        let (u, v) = px(x, y);
        points[k] = Keypoint {
            x: u as f32,
            y: v as f32,
            score: 1.0,
        };
    }
    Keypoints { points }
}

/// An infant lying head up (+y) on the flat bed: nose at y 0.25, shoulders at 0.15 (x ±0.07), hips at −0.05.
pub fn infant_head_up() -> Keypoints {
    keypoints(
        13,
        &[
            (0, 0.0, 0.25),
            (1, -0.02, 0.27),
            (2, 0.02, 0.27),
            (5, -0.07, 0.15),
            (6, 0.07, 0.15),
            (11, -0.05, -0.05),
            (12, 0.05, -0.05),
        ],
    )
}

/// `f` on the view of [`infant_head_up`] on the flat bed under `quilt_mask` (the infant's mask empty).
pub fn with_view<T>(quilt_mask: &Mask, f: impl FnOnce(&crate::primitives::View) -> T) -> T {
    let (cam, kp, depth, workspace) = (camera(), infant_head_up(), flat_depth(), bed());
    let infant_mask = quilt(&[]);
    f(&crate::primitives::View {
        camera: &cam,
        depth: &depth,
        keypoints: &kp,
        quilt: quilt_mask,
        infant: &infant_mask,
        workspace: &workspace,
    })
}
