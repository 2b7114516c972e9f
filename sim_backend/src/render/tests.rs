use super::raster::for_each_covered_pixel;
use super::*;
use crate::geometry::Shape;
use crate::math::*;
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::collections::HashMap;
use tuck_api::Camera;

const SKIN: Material = Material::Skin {
    tone: [224, 180, 150],
};

fn quiet() -> RenderOptions {
    RenderOptions {
        rgb_noise: 0.0,
        ..RenderOptions::default()
    }
}

/// A horizontal rectangle at height `z`, corners counter-clockwise seen from above.
fn horizontal_quad(
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
    z: f32,
    instance: u8,
    material: Material,
) -> Mesh {
    quad_mesh(
        [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]],
        instance,
        material,
    )
}

/// A camera looking mostly down but rotated off vertical, for testing the general pose path.
fn tilted_camera() -> Camera {
    let rotation = Rotation3::from_euler_angles(0.25, -0.15, 0.4).into_inner()
        * Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let position = [0.1, -0.2, 1.3];
    let mut world_from_camera = [[0.0; 4]; 4];
    for r in 0..3 {
        for c in 0..3 {
            world_from_camera[r][c] = rotation[(r, c)];
        }
        world_from_camera[r][3] = position[r];
    }
    world_from_camera[3][3] = 1.0;
    Camera {
        width: 160,
        height: 120,
        fx: 210.0,
        fy: 190.0,
        cx: 81.3,
        cy: 58.7,
        world_from_camera,
    }
}

fn luminance(frame: &Frame, i: usize) -> f32 {
    frame.rgb[3 * i..3 * i + 3]
        .iter()
        .map(|&c| f32::from(c))
        .sum::<f32>()
        / 3.0
}

#[test]
fn horizontal_quad_has_exact_depth_and_instance() {
    let camera = overhead_camera(160, 120, 400.0, [0.0, 0.0, 1.0]);
    let quad = horizontal_quad(-0.1, 0.1, -0.07, 0.05, 0.2, 7, SKIN);
    let frame = render(&camera, &[&quad], &quiet());
    assert_eq!(frame.depth.len(), 160 * 120);
    let mut covered = 0;
    for row in 0..120 {
        for col in 0..160 {
            let i = row * 160 + col;
            let p = unproject(&camera, col as f32 + 0.5, row as f32 + 0.5, 0.8);
            let margin = 1e-4;
            let inside = p[0] > -0.1 + margin
                && p[0] < 0.1 - margin
                && p[1] > -0.07 + margin
                && p[1] < 0.05 - margin;
            let outside = p[0] < -0.1 - margin
                || p[0] > 0.1 + margin
                || p[1] < -0.07 - margin
                || p[1] > 0.05 + margin;
            if inside {
                covered += 1;
                assert!(
                    (frame.depth[i] - 0.8).abs() < 1e-4,
                    "depth {} at {col},{row}",
                    frame.depth[i]
                );
                assert_eq!(frame.instance[i], 7);
            } else if outside {
                assert_eq!(frame.depth[i], 0.0, "at {col},{row}");
                assert_eq!(frame.instance[i], 0);
            }
        }
    }
    // 0.2 m × 0.12 m at 500 px/m.
    assert_eq!(covered, 100 * 60);
}

#[test]
fn tilted_plane_depth_is_perspective_correct() {
    // Plane n·p = c with n = (−0.3, 0.2, 1): z = 0.3 + 0.3x − 0.2y.
    let n = [-0.3f64, 0.2, 1.0];
    let c = 0.3f64;
    let z_at = |x: f32, y: f32| 0.3 + 0.3 * x - 0.2 * y;
    let s = 1.5;
    let plane = quad_mesh(
        [
            [-s, -s, z_at(-s, -s)],
            [s, -s, z_at(s, -s)],
            [s, s, z_at(s, s)],
            [-s, s, z_at(-s, s)],
        ],
        3,
        SKIN,
    );
    for camera in [
        overhead_camera(160, 120, 200.0, [0.05, 0.02, 1.2]),
        tilted_camera(),
    ] {
        // Seen from the tilted camera the plane reaches behind it, so this also tests near clipping.
        let behind = plane
            .positions
            .iter()
            .any(|&p| project(&camera, p).is_none());
        assert_eq!(
            behind,
            camera != overhead_camera(160, 120, 200.0, [0.05, 0.02, 1.2])
        );
        let frame = render(&camera, &[&plane], &quiet());
        let m = camera.world_from_camera;
        let eye = [m[0][3], m[1][3], m[2][3]];
        let mut checked = 0;
        for row in (0..120).step_by(7) {
            for col in (0..160).step_by(9) {
                // Camera-frame ray with unit Z, so the ray parameter is the depth.
                let d_cam = [
                    (col as f64 + 0.5 - camera.cx) / camera.fx,
                    (row as f64 + 0.5 - camera.cy) / camera.fy,
                    1.0,
                ];
                let d: Vec<f64> = (0..3)
                    .map(|r| (0..3).map(|k| m[r][k] * d_cam[k]).sum())
                    .collect();
                let n_dot = |v: &[f64]| n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
                let expected = (c - n_dot(&eye)) / n_dot(&d);
                let got = frame.depth[row * 160 + col];
                assert!(
                    (f64::from(got) - expected).abs() < 1e-4,
                    "pixel {col},{row}: depth {got}, ray-plane {expected}"
                );
                checked += 1;
            }
        }
        assert!(checked > 200);
    }
}

#[test]
fn project_unproject_round_trip_and_conventions() {
    let camera = overhead_camera(640, 480, 500.0, [0.3, -0.2, 1.5]);
    let foot = project(&camera, [0.3, -0.2, 0.0]).unwrap();
    assert!((foot[0] - 320.0).abs() < 1e-4 && (foot[1] - 240.0).abs() < 1e-4);
    assert!((foot[2] - 1.5).abs() < 1e-6);
    // World +y is toward the top of the image, +x toward the right.
    let up = project(&camera, [0.3, 0.0, 0.0]).unwrap();
    assert!(up[1] < 240.0 && (up[0] - 320.0).abs() < 1e-4);
    let right = project(&camera, [0.5, -0.2, 0.0]).unwrap();
    assert!(right[0] > 320.0 && (right[1] - 240.0).abs() < 1e-4);
    // Behind the camera.
    assert!(project(&camera, [0.3, -0.2, 2.0]).is_none());

    for camera in [camera, tilted_camera()] {
        for k in 0..50 {
            let t = k as f32 * 0.37;
            let world = [0.3 * t.sin(), 0.25 * (1.3 * t).cos(), 0.2 * (0.7 * t).sin()];
            let [u, v, z] = project(&camera, world).unwrap();
            let back = unproject(&camera, u, v, z);
            assert!(norm(sub(back, world)) < 1e-5, "{world:?} → {back:?}");
        }
    }
}

#[test]
fn sphere_covers_its_analytic_area() {
    let (f, r, distance) = (400.0, 0.1f32, 1.0f32);
    let camera = overhead_camera(160, 120, f, [0.0, 0.0, 1.1]);
    let centre = [0.0, 0.0, 1.1 - distance];
    let sphere = tessellate(
        &Shape::Capsule {
            a: centre,
            b: centre,
            radius: r,
        },
        32,
        5,
        SKIN,
    );
    let frame = render(&camera, &[&sphere], &quiet());
    let covered = frame.instance.iter().filter(|&&id| id == 5).count() as f32;
    let expected = std::f32::consts::PI * (f as f32 * r / distance).powi(2);
    assert!(
        (covered / expected - 1.0).abs() < 0.05,
        "covered {covered}, expected {expected}"
    );
    // The centre of the sphere's image is its nearest point.
    let i = 60 * 160 + 80;
    assert!((frame.depth[i] - (distance - r)).abs() < 2e-3);
}

#[test]
fn tessellated_shapes_lie_on_their_surfaces_with_outward_normals() {
    let shapes = [
        Shape::Capsule {
            a: [0.0, 0.0, 0.1],
            b: [0.2, 0.05, 0.12],
            radius: 0.04,
        },
        Shape::Ellipsoid {
            center: [0.1, 0.0, 0.1],
            radii: [0.08, 0.06, 0.05],
            axes: [[0.8, 0.6, 0.0], [-0.6, 0.8, 0.0], [0.0, 0.0, 1.0]],
        },
    ];
    for shape in &shapes {
        let mesh = tessellate(shape, 16, 1, SKIN);
        assert!(mesh.triangles.len() > 100);
        assert_eq!(mesh.positions.len(), mesh.normals.len());
        assert_eq!(mesh.positions.len(), mesh.uvs.len());
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            let (distance, outward) = shape.distance(*p);
            assert!(distance.abs() < 1e-4, "{p:?} is {distance} off the surface");
            assert!(dot(*n, outward) > 0.99 && (norm(*n) - 1.0).abs() < 1e-4);
        }
        for t in &mesh.triangles {
            let p = t.map(|k| mesh.positions[k as usize]);
            let face = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            assert!(
                dot(face, mesh.normals[t[0] as usize]) > 0.0,
                "inward-wound triangle"
            );
        }
    }
}

#[test]
fn nearer_mesh_wins_depth_and_instance_in_either_order() {
    let camera = overhead_camera(160, 120, 200.0, [0.0, 0.0, 1.0]);
    let low = horizontal_quad(-0.2, 0.1, -0.1, 0.1, 0.1, 1, SKIN);
    let high = horizontal_quad(-0.1, 0.2, -0.1, 0.1, 0.3, 2, Material::Sheet { seed: 3 });
    for meshes in [[&low, &high], [&high, &low]] {
        let frame = render(&camera, &meshes, &quiet());
        let pixel_at = |x: f32| {
            let [u, v, _] = project(&camera, [x, 0.0, 0.2]).unwrap();
            v as usize * 160 + u as usize
        };
        let overlap = pixel_at(0.0);
        assert_eq!(frame.instance[overlap], 2);
        assert!((frame.depth[overlap] - 0.7).abs() < 1e-4);
        let low_only = pixel_at(-0.15);
        assert_eq!(frame.instance[low_only], 1);
        assert!((frame.depth[low_only] - 0.9).abs() < 1e-4);
        assert_eq!(frame.instance[pixel_at(0.15)], 2);
    }
}

#[test]
fn grid_mesh_is_two_sided() {
    let n = 8;
    let at = |a: usize, b: usize| [-0.14 + 0.04 * a as f32, -0.14 + 0.04 * b as f32, 0.2];
    // j along +x, i along +y: normals up. Swapping the roles turns the cloth upside down.
    let up: Vec<V3> = (0..n * n).map(|k| at(k % n, k / n)).collect();
    let down: Vec<V3> = (0..n * n).map(|k| at(k / n, k % n)).collect();
    let front = grid_mesh(&up, n, 4, SKIN);
    let back = grid_mesh(&down, n, 4, SKIN);
    assert_eq!(front.triangles.len(), 2 * 49);
    assert_eq!(front.uvs[n * n - 1], [1.0, 1.0]);
    assert_eq!(front.uvs[1], [1.0 / 7.0, 0.0]);
    assert!(front
        .normals
        .iter()
        .all(|nrm| dot(*nrm, [0.0, 0.0, 1.0]) > 0.9999));
    assert!(back
        .normals
        .iter()
        .all(|nrm| dot(*nrm, [0.0, 0.0, -1.0]) > 0.9999));

    let camera = overhead_camera(160, 120, 200.0, [0.0, 0.0, 1.0]);
    let seen_front = render(&camera, &[&front], &quiet());
    let seen_back = render(&camera, &[&back], &quiet());
    assert_eq!(seen_front.instance, seen_back.instance);
    let covered: Vec<usize> = (0..160 * 120)
        .filter(|&i| seen_back.instance[i] == 4)
        .collect();
    assert!(covered.len() > 1000);
    let mean =
        |f: &Frame| covered.iter().map(|&i| luminance(f, i)).sum::<f32>() / covered.len() as f32;
    let (lit_front, lit_back) = (mean(&seen_front), mean(&seen_back));
    // Lit through its flipped normal, not left at ambient (which would be ~0.37 of this).
    assert!(
        (lit_back / lit_front - 1.0).abs() < 0.03,
        "front {lit_front}, back {lit_back}"
    );
}

#[test]
fn same_seed_same_frame_other_seed_other_noise() {
    let camera = overhead_camera(160, 120, 200.0, [0.0, 0.0, 1.0]);
    let sheet = horizontal_quad(-0.6, 0.6, -0.4, 0.4, 0.0, 1, Material::Sheet { seed: 9 });
    let body = tessellate(
        &Shape::Capsule {
            a: [-0.1, 0.0, 0.08],
            b: [0.1, 0.02, 0.08],
            radius: 0.05,
        },
        16,
        2,
        SKIN,
    );
    let meshes = [&sheet, &body];
    let options = RenderOptions {
        seed: 11,
        ..RenderOptions::default()
    };
    let first = render(&camera, &meshes, &options);
    let again = render(&camera, &meshes, &options);
    assert_eq!(first, again);
    let other = render(
        &camera,
        &meshes,
        &RenderOptions {
            seed: 12,
            ..options.clone()
        },
    );
    assert_eq!(first.depth, other.depth);
    assert_eq!(first.instance, other.instance);
    let differing = first
        .rgb
        .iter()
        .zip(&other.rgb)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differing > first.rgb.len() / 2,
        "only {differing} channel values changed"
    );

    let noisy_depth = RenderOptions {
        depth_noise_m: 0.002,
        ..options.clone()
    };
    let noisy = render(&camera, &meshes, &noisy_depth);
    assert_eq!(noisy.instance, first.instance);
    assert!(noisy.depth.iter().zip(&first.depth).any(|(a, b)| a != b));
    assert_eq!(noisy, render(&camera, &meshes, &noisy_depth));
}

/// Counts colour clusters (8 levels per channel holding ≥ 0.2% of pixels) and the fraction of strong edges.
fn texture_statistics(frame: &Frame) -> (usize, f32) {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut bins: HashMap<[u8; 3], usize> = HashMap::new();
    for px in frame.rgb.chunks(3) {
        *bins
            .entry([px[0] >> 5, px[1] >> 5, px[2] >> 5])
            .or_default() += 1;
    }
    let clusters = bins.values().filter(|&&count| count * 500 >= w * h).count();
    let mut strong = 0;
    for row in 0..h {
        for col in 0..w - 1 {
            let i = 3 * (row * w + col);
            let diff: i32 = (0..3)
                .map(|c| (i32::from(frame.rgb[i + c]) - i32::from(frame.rgb[i + 3 + c])).abs())
                .sum();
            if diff > 60 {
                strong += 1;
            }
        }
    }
    (clusters, strong as f32 / (h * (w - 1)) as f32)
}

#[test]
fn quilt_is_richly_textured_and_skin_is_not() {
    let camera = overhead_camera(160, 120, 180.0, [0.0, 0.0, 1.0]);
    for seed in 0..6 {
        let quilt = horizontal_quad(-0.5, 0.5, -0.5, 0.5, 0.0, 1, Material::Quilt { seed });
        let frame = render(&camera, &[&quilt], &quiet());
        assert!(frame.instance.iter().all(|&id| id == 1));
        let (clusters, strong) = texture_statistics(&frame);
        assert!(
            clusters > 10 && strong > 0.01,
            "quilt seed {seed}: {clusters} clusters, {strong} strong edges"
        );
    }
    let skin = horizontal_quad(-0.5, 0.5, -0.5, 0.5, 0.0, 1, SKIN);
    let frame = render(&camera, &[&skin], &quiet());
    let (clusters, strong) = texture_statistics(&frame);
    assert!(
        clusters <= 4 && strong == 0.0,
        "skin: {clusters} clusters, {strong} strong edges"
    );
    // Up to shading and vignetting (which scale all channels alike) the colour is constant.
    let chroma: Vec<[f32; 2]> = frame
        .rgb
        .chunks(3)
        .map(|p| {
            let sum = p.iter().map(|&c| f32::from(c)).sum::<f32>();
            [f32::from(p[0]) / sum, f32::from(p[2]) / sum]
        })
        .collect();
    for k in 0..2 {
        let (lo, hi) = chroma
            .iter()
            .fold((1.0f32, 0.0f32), |(lo, hi), c| (lo.min(c[k]), hi.max(c[k])));
        assert!(hi - lo < 0.01, "skin chromaticity spread {}", hi - lo);
    }
    // Smooth without noise: neighbours differ by little.
    let w = 160;
    for row in 0..119 {
        for col in 0..159 {
            let i = 3 * (row * w + col);
            for c in 0..3 {
                let right = (i32::from(frame.rgb[i + c]) - i32::from(frame.rgb[i + 3 + c])).abs();
                let below =
                    (i32::from(frame.rgb[i + c]) - i32::from(frame.rgb[i + 3 * w + c])).abs();
                assert!(right <= 2 && below <= 2, "jump at {col},{row}");
            }
        }
    }
}

#[test]
fn other_materials_render_and_vary() {
    let camera = overhead_camera(160, 120, 180.0, [0.0, 0.0, 1.0]);
    for material in [
        Material::Sheet { seed: 4 },
        Material::Clothing {
            base: [120, 170, 220],
            print: [250, 250, 250],
        },
        Material::Clothing {
            base: [240, 200, 90],
            print: [60, 60, 60],
        },
        Material::Hair {
            color: [90, 60, 30],
        },
    ] {
        let quad = horizontal_quad(-0.5, 0.5, -0.5, 0.5, 0.0, 1, material.clone());
        let frame = render(&camera, &[&quad], &quiet());
        let (clusters, _) = texture_statistics(&frame);
        let lum: Vec<f32> = (0..160 * 120).map(|i| luminance(&frame, i)).collect();
        let mean = lum.iter().sum::<f32>() / lum.len() as f32;
        let variance = lum.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / lum.len() as f32;
        assert!(mean > 30.0, "{material:?} too dark: {mean}");
        assert!(
            clusters >= 1 && variance > 2.0,
            "{material:?} flat: variance {variance}"
        );
    }
}

#[test]
fn shared_edges_are_filled_exactly_once() {
    let (w, h) = (64, 64);
    let mut hits = vec![0u32; w * h];
    let count = |tri: [[f64; 2]; 3], hits: &mut Vec<u32>| {
        for_each_covered_pixel(tri, w, h, |c, r| hits[r * w + c] += 1);
    };
    // A square split along a diagonal through pixel centres, both windings.
    count([[10.0, 10.0], [50.0, 10.0], [50.0, 50.0]], &mut hits);
    count([[10.0, 10.0], [10.0, 50.0], [50.0, 50.0]], &mut hits);
    assert_eq!(hits.iter().sum::<u32>(), 40 * 40);
    assert!(hits.iter().all(|&k| k <= 1));
    // A fan of four around a pixel centre, with every edge through pixel centres.
    hits.fill(0);
    let centre = [30.5, 30.5];
    let corners = [[10.0, 10.0], [51.0, 10.0], [51.0, 51.0], [10.0, 51.0]];
    for k in 0..4 {
        count([centre, corners[k], corners[(k + 1) % 4]], &mut hits);
    }
    assert_eq!(hits.iter().sum::<u32>(), 41 * 41);
    assert!(hits.iter().all(|&k| k <= 1));
}

#[test]
fn degenerate_input_never_panics() {
    let camera = overhead_camera(64, 48, 60.0, [0.0, 0.0, 1.0]);
    let mut mesh = horizontal_quad(-0.2, 0.2, -0.2, 0.2, 0.0, 9, SKIN);
    mesh.positions.push([f32::NAN, 0.0, 0.0]);
    mesh.positions.push([0.0, 0.0, 1.5]); // behind the camera
    mesh.positions.push([0.1, 0.1, 0.999_9]); // inside the near plane
    mesh.triangles.extend([
        [0, 1, 4],
        [0, 1, 5],
        [0, 2, 6],
        [0, 1, 99],
        [1, 1, 2],
        [0, 0, 0],
    ]);
    mesh.normals.truncate(2); // missing normals fall back to flat shading
    let empty = grid_mesh(&[], 0, 1, SKIN);
    let short = grid_mesh(&[[0.0; 3]; 3], 4, 1, SKIN);
    assert!(empty.triangles.is_empty() && short.triangles.is_empty());
    let frame = render(&camera, &[&mesh, &empty, &short], &RenderOptions::default());
    assert!(frame.instance.iter().filter(|&&id| id == 9).count() > 500);
    assert!(frame.depth.iter().all(|d| d.is_finite()));

    let mut singular = camera.clone();
    singular.world_from_camera = [[0.0; 4]; 4];
    let blank = render(&singular, &[&mesh], &RenderOptions::default());
    assert!(blank.instance.iter().all(|&id| id == 0) && blank.depth.iter().all(|&d| d == 0.0));
    assert!(project(&singular, [0.0; 3]).is_none());
    let nothing = render(
        &overhead_camera(0, 0, 60.0, [0.0, 0.0, 1.0]),
        &[&mesh],
        &RenderOptions::default(),
    );
    assert!(nothing.rgb.is_empty());
    let weird = RenderOptions {
        light_dir: [0.0; 3],
        ambient: f32::NAN,
        rgb_noise: f32::INFINITY,
        ..RenderOptions::default()
    };
    render(&camera, &[&mesh], &weird);
}

/// The crib scene at camera resolution: mattress, a wavy quilt grid and a capsule/ellipsoid body.
fn crib_scene() -> Vec<Mesh> {
    let n = 60;
    let quilt: Vec<V3> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k / n) as f32, (k % n) as f32);
            let (x, y) = (
                -0.35 + 0.7 * j / (n - 1) as f32,
                -0.45 + 0.9 * i / (n - 1) as f32,
            );
            [x, y, 0.12 + 0.03 * (x * 17.0).sin() * (y * 11.0).cos()]
        })
        .collect();
    let limb = |a: V3, b: V3, radius: f32| {
        tessellate(
            &Shape::Capsule { a, b, radius },
            16,
            3,
            Material::Clothing {
                base: [150, 190, 230],
                print: [255, 255, 255],
            },
        )
    };
    vec![
        horizontal_quad(-0.6, 0.6, -0.45, 0.45, 0.0, 1, Material::Sheet { seed: 2 }),
        grid_mesh(&quilt, n, 2, Material::Quilt { seed: 5 }),
        tessellate(
            &Shape::Ellipsoid {
                center: [0.0, 0.3, 0.08],
                radii: [0.07, 0.08, 0.06],
                axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            },
            24,
            4,
            Material::Skin {
                tone: [230, 190, 160],
            },
        ),
        limb([0.0, 0.15, 0.08], [0.0, -0.1, 0.08], 0.08),
        limb([-0.1, 0.12, 0.06], [-0.25, 0.0, 0.05], 0.03),
        limb([0.1, 0.12, 0.06], [0.25, 0.0, 0.05], 0.03),
        limb([-0.05, -0.15, 0.05], [-0.07, -0.35, 0.04], 0.035),
        limb([0.05, -0.15, 0.05], [0.07, -0.35, 0.04], 0.035),
    ]
}

#[test]
fn timing_640x480_crib_scene() {
    let scene = crib_scene();
    let meshes: Vec<&Mesh> = scene.iter().collect();
    let triangles: usize = scene.iter().map(|m| m.triangles.len()).sum();
    let camera = overhead_camera(640, 480, 560.0, [0.0, 0.0, 1.0]);
    let options = RenderOptions::default();
    let mut best = f64::INFINITY;
    let mut frame = None;
    for _ in 0..5 {
        let start = std::time::Instant::now();
        frame = Some(render(&camera, &meshes, &options));
        best = best.min(start.elapsed().as_secs_f64());
    }
    let frame = frame.unwrap();
    println!(
        "render 640x480, {triangles} triangles: {:.2} ms (best of 5)",
        best * 1e3
    );
    assert!(
        frame.instance.iter().all(|&id| id > 0),
        "the mattress fills the view"
    );
    for id in 1..=4 {
        assert!(frame.instance.contains(&id), "instance {id} not visible");
    }
}

#[test]
fn png_writers_produce_decodable_files() {
    let scene = crib_scene();
    let meshes: Vec<&Mesh> = scene.iter().collect();
    let camera = overhead_camera(96, 72, 72.0, [0.0, 0.0, 1.0]);
    let frame = render(&camera, &meshes, &RenderOptions::default());
    let dir = std::env::temp_dir().join(format!("tuck-render-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let levels: Vec<u8> = (0..25).map(|k| (k % 6) as u8).collect();
    let cases: [(&str, u32, u32); 4] = [
        ("rgb", 96, 72),
        ("depth", 96, 72),
        ("instance", 96, 72),
        ("grid", 40, 40),
    ];
    for (name, width, height) in cases {
        let path = dir.join(format!("{name}.png"));
        match name {
            "rgb" => write_rgb_png(&path, &frame),
            "depth" => write_depth_png(&path, &frame),
            "instance" => write_instance_png(&path, &frame),
            _ => write_grid_png(&path, &levels, 5, 5),
        }
        .unwrap();
        let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buffer = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buffer).unwrap();
        assert_eq!(
            (info.width, info.height, info.color_type),
            (width, height, png::ColorType::Rgb),
            "{name}"
        );
        if name == "rgb" {
            assert_eq!(&buffer[..info.buffer_size()], &frame.rgb[..]);
        }
    }
    assert!(write_grid_png(&dir.join("bad.png"), &levels, 6, 5).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_camera_settings_give_a_d435_view_and_a_small_per_seed_jitter() {
    use super::CameraSettings;
    let settings = CameraSettings::default();
    let nominal = settings.nominal();
    assert_eq!((nominal.width, nominal.height), (360, 640));
    // 42° across 360 px and 69° along 640 px: about the same focal length both ways.
    assert!((nominal.fx - 468.9).abs() < 0.5 && (nominal.fy - 465.6).abs() < 0.5);
    let centre = |c: &tuck_api::Camera| [0, 1, 2].map(|k| c.world_from_camera[k][3]);
    let mut differ = 0;
    for seed in 0..50 {
        let camera = settings.for_seed(seed);
        let (c, n) = (centre(&camera), centre(&nominal));
        for k in 0..3 {
            assert!(
                (c[k] - n[k]).abs() <= settings.jitter_m + 1e-9,
                "seed {seed}"
            );
        }
        // The optical axis stays within the jitter of straight down.
        let down = -camera.world_from_camera[2][2];
        assert!(
            down > (2.0 * settings.jitter_deg).to_radians().cos(),
            "seed {seed}"
        );
        differ += usize::from(camera != nominal);
        assert_eq!(camera, settings.for_seed(seed));
    }
    assert_eq!(differ, 50);
    // The mattress straight below the nominal camera is in the middle of its image.
    let [u, v, z] = project(&nominal, [0.03, -0.15, 0.0]).unwrap();
    assert!((u - 180.0).abs() < 1e-3 && (v - 320.0).abs() < 1e-3 && (z - 1.3).abs() < 1e-6);
}
