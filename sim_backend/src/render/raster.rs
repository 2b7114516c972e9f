//! The rasterizer: vertices are moved to the camera frame once per mesh; each triangle is clipped to the
//! near plane, projected, and its clamped bounding box scanned with incremental fixed-point edge
//! functions (exact top-left rule, so shared edges are drawn exactly once) against a 1/Z buffer that
//! records which triangle is visible at each pixel centre. A deferred pass then shades every pixel once,
//! interpolating normal and uv perspective-correctly.

use super::camera::Projector;
use super::material::Texture;
use super::mesh::Mesh;
use super::noise::{gaussian, mix64, value_noise};
use crate::math::*;
use tuck_api::Camera;

/// Near clipping plane, metres of camera Z: what lies nearer is cut away.
pub(crate) const NEAR_M: f64 = 0.01;
/// Sub-pixel precision of the fixed-point rasterizer.
const SUBPIXEL_BITS: u32 = 8;
const SUBPIXEL: i64 = 1 << SUBPIXEL_BITS;
/// (Clipped) triangles reaching beyond this many pixels from the image origin are skipped, which keeps
/// the fixed-point edge products (≈ 2·(2^20·2^8)² < 2^63) inside i64. At the 1 cm near plane and
/// f = 500 px that takes geometry ~20 m off to the side, far outside any crib scene.
const MAX_SCREEN_PX: f64 = (1u64 << 20) as f64;
/// Strength of the vignetting: brightness falls by this fraction at the image corners.
const VIGNETTE: f32 = 0.2;

/// Lighting, noise and seeding for [`render`].
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Unit vector pointing toward the light, world frame.
    pub light_dir: [f32; 3],
    /// Fraction of light that arrives regardless of orientation, 0..1.
    pub ambient: f32,
    /// Overall brightness: irradiance is scaled by this (1 = the nominal lamp).
    pub exposure: f32,
    /// Standard deviation of per-pixel, per-channel sensor noise, in 0..255 units.
    pub rgb_noise: f32,
    /// Standard deviation of depth noise, metres (applied where a surface was hit).
    pub depth_noise_m: f32,
    /// Noise seed: the same seed gives an identical frame.
    pub seed: u64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            // Slightly off vertical, like a ceiling light not quite above the crib.
            light_dir: normalize_or([0.25, -0.3, 1.0], [0.0, 0.0, 1.0]),
            ambient: 0.35,
            exposure: 1.0,
            rgb_noise: 2.0,
            depth_noise_m: 0.0,
            seed: 0,
        }
    }
}

/// One rendered RGB-D frame with its instance buffer, all row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// RGB8.
    pub rgb: Vec<u8>,
    /// Metres along the optical axis (camera-frame Z); 0.0 where nothing was hit.
    pub depth: Vec<f32>,
    /// `Mesh::instance` of the visible surface; 0 where nothing was hit.
    pub instance: Vec<u8>,
}

/// Per pixel: the nearest surface's 1/Z (0 = nothing) and which triangle it belongs to.
struct VisibilityBuffer {
    inv_z: Vec<f32>,
    mesh: Vec<u32>,
    triangle: Vec<u32>,
}

/// Perspective-correct barycentrics as planes over the screen. For camera-frame vertices c0, c1, c2 and
/// the pixel's ray d = ((u − cx)/fx, (v − cy)/fy, 1), the weights w′ = [c0 c1 c2]⁻¹·d are linear in (u, v);
/// the ray meets the triangle's plane at Σ w′ᵢ cᵢ / Σ w′ᵢ, so 1/Z = Σ w′ᵢ and the surface weights are
/// w′ᵢ·Z. Unlike screen-space interpolation this needs no projected vertex, so near-clipped triangles
/// shade exactly like whole ones.
#[derive(Clone, Copy, Debug)]
struct PerspectivePlanes {
    /// Row i: w′ᵢ = row[0]·u + row[1]·v + row[2].
    weights: [[f64; 3]; 3],
    /// Their sum: 1/Z over the screen.
    inv_z: [f64; 3],
}

impl PerspectivePlanes {
    /// `None` when the triangle is degenerate or its plane passes through the eye (seen edge-on).
    fn new(c: [[f64; 3]; 3], projector: &Projector) -> Option<PerspectivePlanes> {
        let cross3 = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        // Rows of the inverse of the matrix with columns c0, c1, c2.
        let rows = [cross3(c[1], c[2]), cross3(c[2], c[0]), cross3(c[0], c[1])];
        let det = rows[0][0] * c[0][0] + rows[0][1] * c[0][1] + rows[0][2] * c[0][2];
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let (fx, fy, cx, cy) = (projector.fx, projector.fy, projector.cx, projector.cy);
        let weights = rows.map(|r| {
            let r = r.map(|x| x / det);
            // Fold the intrinsics in: d = (u/fx − cx/fx, v/fy − cy/fy, 1).
            [r[0] / fx, r[1] / fy, r[2] - r[0] * cx / fx - r[1] * cy / fy]
        });
        let inv_z = [0, 1, 2].map(|k| weights[0][k] + weights[1][k] + weights[2][k]);
        if !inv_z.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(PerspectivePlanes { weights, inv_z })
    }
}

/// Renders `meshes` as seen by `camera`. Deterministic: identical inputs give identical bytes.
/// Degenerate input never panics: triangles with out-of-range indices, non-finite vertices or no area
/// are skipped; a camera whose pose cannot be inverted sees nothing.
pub fn render(camera: &Camera, meshes: &[&Mesh], options: &RenderOptions) -> Frame {
    let width = camera.width as usize;
    let height = camera.height as usize;
    let pixels = width * height;
    let mut visibility = VisibilityBuffer {
        inv_z: vec![0.0; pixels],
        mesh: vec![0; pixels],
        triangle: vec![0; pixels],
    };
    let Some(projector) = Projector::new(camera) else {
        return shade_empty(camera, options);
    };
    for (mesh_index, mesh) in meshes.iter().enumerate() {
        // Each vertex is transformed once, however many triangles share it.
        let camera_vertices = to_camera_frame(&projector, mesh);
        for (triangle_index, triangle) in mesh.triangles.iter().enumerate() {
            if let Some(vertices) = triangle_vertices(&camera_vertices, triangle) {
                rasterize(
                    &mut visibility,
                    &projector,
                    vertices,
                    width,
                    height,
                    mesh_index as u32,
                    triangle_index as u32,
                );
            }
        }
    }
    shade(&projector, camera, meshes, &visibility, options)
}

/// Camera-frame vertex positions; `None` for non-finite ones.
fn to_camera_frame(projector: &Projector, mesh: &Mesh) -> Vec<Option<[f64; 3]>> {
    mesh.positions
        .iter()
        .map(|p| {
            let c = projector.to_camera(p.map(f64::from));
            c.iter().all(|x| x.is_finite()).then_some(c)
        })
        .collect()
}

/// The triangle's three vertices, or `None` when an index is out of range or a vertex is not finite.
#[inline(always)]
fn triangle_vertices(vertices: &[Option<[f64; 3]>], triangle: &[u32; 3]) -> Option<[[f64; 3]; 3]> {
    let at = |k: usize| *vertices.get(triangle[k] as usize)?;
    Some([at(0)?, at(1)?, at(2)?])
}

/// Clips a camera-frame triangle to Z ≥ [`NEAR_M`] and returns the resulting polygon (0, 3 or 4 vertices)
/// in pixel coordinates.
fn clip_and_project(c: [[f64; 3]; 3], projector: &Projector) -> ([[f64; 2]; 4], usize) {
    let mut out = [[0.0; 2]; 4];
    let mut count = 0;
    let to_pixel = |p: [f64; 3]| {
        [
            projector.fx * p[0] / p[2] + projector.cx,
            projector.fy * p[1] / p[2] + projector.cy,
        ]
    };
    for k in 0..3 {
        let a = c[k];
        let b = c[(k + 1) % 3];
        let (a_in, b_in) = (a[2] >= NEAR_M, b[2] >= NEAR_M);
        if a_in {
            out[count] = to_pixel(a);
            count += 1;
        }
        if a_in != b_in {
            // Always interpolate from the inside vertex, so the triangle on the other side of a shared edge
            // computes the very same crossing point and no crack opens between them.
            let (inside, outside) = if a_in { (a, b) } else { (b, a) };
            let t = (NEAR_M - inside[2]) / (outside[2] - inside[2]);
            let crossing = [
                inside[0] + t * (outside[0] - inside[0]),
                inside[1] + t * (outside[1] - inside[1]),
                NEAR_M,
            ];
            out[count] = to_pixel(crossing);
            count += 1;
        }
    }
    (out, count)
}

/// Depth-tests one triangle into the visibility buffer.
fn rasterize(
    visibility: &mut VisibilityBuffer,
    projector: &Projector,
    vertices: [[f64; 3]; 3],
    width: usize,
    height: usize,
    mesh_index: u32,
    triangle_index: u32,
) {
    let Some(planes) = PerspectivePlanes::new(vertices, projector) else {
        return;
    };
    let [slope_u, slope_v, at_origin] = planes.inv_z;
    let (polygon, count) = clip_and_project(vertices, projector);
    // A fan over the clipped polygon; the fill rule keeps its inner edge single.
    for k in 1..count.saturating_sub(1) {
        let corners = [polygon[0], polygon[k], polygon[k + 1]];
        for_each_covered_pixel(corners, width, height, |col, row| {
            let u = col as f64 + 0.5;
            let v = row as f64 + 0.5;
            let inv_z = (at_origin + slope_u * u + slope_v * v) as f32;
            let i = row * width + col;
            // Strictly nearer wins, so at exact ties the first-drawn surface stays: deterministic.
            if inv_z > visibility.inv_z[i] {
                visibility.inv_z[i] = inv_z;
                visibility.mesh[i] = mesh_index;
                visibility.triangle[i] = triangle_index;
            }
        });
    }
}

/// Calls `visit(col, row)` for every pixel whose centre the triangle covers. Coordinates are snapped to
/// 1/256 px and edge functions evaluated in integers, so the top-left rule is exact: a pixel centre on an
/// edge shared by two triangles belongs to exactly one of them. Either winding is accepted.
#[inline(always)]
pub(crate) fn for_each_covered_pixel(
    corners: [[f64; 2]; 3],
    width: usize,
    height: usize,
    mut visit: impl FnMut(usize, usize),
) {
    if width == 0 || height == 0 {
        return;
    }
    let mut fixed = [[0i64; 2]; 3];
    for (f, c) in fixed.iter_mut().zip(corners) {
        if !c.iter().all(|x| x.abs() < MAX_SCREEN_PX) {
            return;
        }
        *f = [
            (c[0] * SUBPIXEL as f64).round() as i64,
            (c[1] * SUBPIXEL as f64).round() as i64,
        ];
    }
    let twice_area = (fixed[1][0] - fixed[0][0]) * (fixed[2][1] - fixed[0][1])
        - (fixed[1][1] - fixed[0][1]) * (fixed[2][0] - fixed[0][0]);
    if twice_area == 0 {
        return;
    }
    // Make the interior the positive side of all three edges.
    if twice_area < 0 {
        fixed.swap(1, 2);
    }
    let half = SUBPIXEL / 2;
    let min_x = fixed.iter().map(|p| p[0]).min().unwrap_or(0);
    let max_x = fixed.iter().map(|p| p[0]).max().unwrap_or(0);
    let min_y = fixed.iter().map(|p| p[1]).min().unwrap_or(0);
    let max_y = fixed.iter().map(|p| p[1]).max().unwrap_or(0);
    // Pixels whose centres (col·S + S/2) lie within the box, clamped to the image.
    let ceil_div = |a: i64| -((-a).div_euclid(SUBPIXEL));
    let col_min = ceil_div(min_x - half).max(0);
    let col_max = (max_x - half).div_euclid(SUBPIXEL).min(width as i64 - 1);
    let row_min = ceil_div(min_y - half).max(0);
    let row_max = (max_y - half).div_euclid(SUBPIXEL).min(height as i64 - 1);
    if col_min > col_max || row_min > row_max {
        return;
    }
    let start_x = col_min * SUBPIXEL + half;
    let start_y = row_min * SUBPIXEL + half;
    // Edge a→b: E(p) = dx·(py − ay) − dy·(px − ax), positive inside. Rows run down (y grows), so a top edge
    // is horizontal with dx > 0 and a left edge has dy < 0; other edges exclude their own pixels (bias −1).
    let mut row_value = [0i64; 3];
    let mut step_x = [0i64; 3];
    let mut step_y = [0i64; 3];
    for k in 0..3 {
        let a = fixed[k];
        let b = fixed[(k + 1) % 3];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let top_left = (dy == 0 && dx > 0) || dy < 0;
        let bias = if top_left { 0 } else { -1 };
        row_value[k] = dx * (start_y - a[1]) - dy * (start_x - a[0]) + bias;
        step_x[k] = -dy * SUBPIXEL;
        step_y[k] = dx * SUBPIXEL;
    }
    for row in row_min..=row_max {
        let mut e = row_value;
        for col in col_min..=col_max {
            if (e[0] | e[1] | e[2]) >= 0 {
                visit(col as usize, row as usize);
            }
            // Bounded by the coordinate limit, so these never overflow; wrapping keeps overflow checks
            // out of the hot loop in test builds.
            for (value, step) in e.iter_mut().zip(step_x) {
                *value = value.wrapping_add(step);
            }
        }
        for (value, step) in row_value.iter_mut().zip(step_y) {
            *value = value.wrapping_add(step);
        }
    }
}

/// What the shading pass needs about one triangle, worked out once per frame on its first visible pixel.
struct TriangleSetup {
    planes: PerspectivePlanes,
    normals: [V3; 3],
    uvs: [[f32; 2]; 3],
    /// −1 when the triangle faces away from the camera (two-sided shading flips its normal), else +1.
    facing: f32,
}

impl TriangleSetup {
    fn new(mesh: &Mesh, triangle_index: usize, projector: &Projector) -> Option<TriangleSetup> {
        let triangle = mesh.triangles.get(triangle_index)?;
        let index = triangle.map(|k| k as usize);
        let positions = [
            *mesh.positions.get(index[0])?,
            *mesh.positions.get(index[1])?,
            *mesh.positions.get(index[2])?,
        ];
        let planes = PerspectivePlanes::new(
            positions.map(|p| projector.to_camera(p.map(f64::from))),
            projector,
        )?;
        let face = cross(
            sub(positions[1], positions[0]),
            sub(positions[2], positions[0]),
        );
        let normals = match index.map(|k| mesh.normals.get(k).copied()) {
            [Some(a), Some(b), Some(c)] => [a, b, c],
            // No usable vertex normals: shade flat.
            _ => [normalize_or(face, [0.0, 0.0, 1.0]); 3],
        };
        let uvs = index.map(|k| mesh.uvs.get(k).copied().unwrap_or([0.0, 0.0]));
        // Orient the face like its vertex normals; for a planar triangle the sign of face·(eye − p) is the
        // same at every point p on it, so one vertex decides whether the camera sees its front.
        let normal_sum = add(add(normals[0], normals[1]), normals[2]);
        let outward = if dot(face, normal_sum) < 0.0 {
            scale(face, -1.0)
        } else {
            face
        };
        let eye = projector.eye.map(|x| x as f32);
        let facing = if dot(outward, sub(eye, positions[0])) < 0.0 {
            -1.0
        } else {
            1.0
        };
        Some(TriangleSetup {
            planes,
            normals,
            uvs,
            facing,
        })
    }

    /// Perspective-correct attributes at pixel-centre (u, v): (depth Z, unit shading normal, uv).
    #[inline(always)]
    fn interpolate(&self, u: f64, v: f64) -> (f64, V3, [f32; 2]) {
        let plane = |p: [f64; 3]| p[0] * u + p[1] * v + p[2];
        let depth = 1.0 / plane(self.planes.inv_z);
        let w = self.planes.weights.map(|p| (plane(p) * depth) as f32);
        let [n0, n1, n2] = self.normals;
        let normal = add(add(scale(n0, w[0]), scale(n1, w[1])), scale(n2, w[2]));
        let normal = scale(normalize_or(normal, n0), self.facing);
        let [t0, t1, t2] = self.uvs;
        let uv = [
            w[0] * t0[0] + w[1] * t1[0] + w[2] * t2[0],
            w[0] * t0[1] + w[1] * t1[1] + w[2] * t2[1],
        ];
        (depth, normal, uv)
    }
}

/// Where no surface was hit: the dim floor far below the crib, with a faint blotchiness.
#[inline(always)]
fn background(col: usize, row: usize) -> [f32; 3] {
    let b = 0.9 + 0.2 * value_noise(0x61F0, col as f32 * 0.025, row as f32 * 0.025);
    [0.17 * b, 0.155 * b, 0.14 * b]
}

/// Per-pixel sensor effects shared by every shading path: vignetting, noise, quantisation.
struct Sensor {
    noise_key: u64,
    rgb_noise: f32,
    depth_noise: f32,
    /// Normalised squared distance from the image centre, per column and per row.
    col_r2: Vec<f32>,
    row_r2: Vec<f32>,
}

impl Sensor {
    fn new(width: usize, height: usize, options: &RenderOptions) -> Sensor {
        let finite_or_zero = |x: f32| if x.is_finite() { x.max(0.0) } else { 0.0 };
        let normalised = |k: usize, n: usize| {
            let d = (k as f32 + 0.5) / n as f32 * 2.0 - 1.0;
            0.5 * d * d
        };
        Sensor {
            noise_key: mix64(options.seed ^ 0x7EC5_EED5),
            rgb_noise: finite_or_zero(options.rgb_noise),
            depth_noise: finite_or_zero(options.depth_noise_m),
            col_r2: (0..width).map(|c| normalised(c, width)).collect(),
            row_r2: (0..height).map(|r| normalised(r, height)).collect(),
        }
    }

    #[inline(always)]
    fn expose(&self, colour: [f32; 3], col: usize, row: usize, pixel: usize, out: &mut [u8]) {
        let gain = 255.0 * (1.0 - VIGNETTE * (self.col_r2[col] + self.row_r2[row]));
        let mut value = colour.map(|c| c * gain);
        if self.rgb_noise > 0.0 {
            // Two hashes give the 3 × 40 bits the three channels' samples need.
            let first = mix64(self.noise_key ^ pixel as u64);
            let second = mix64(first);
            let bits = [first, second, (first >> 40) | ((second >> 40) << 24)];
            for (v, b) in value.iter_mut().zip(bits) {
                *v += self.rgb_noise * gaussian(b);
            }
        }
        for (o, v) in out.iter_mut().zip(value) {
            // Round half up; `round` would be a libm call here.
            *o = (v.clamp(0.0, 255.0) + 0.5) as u8;
        }
    }

    #[inline(always)]
    fn depth(&self, depth: f64, pixel: usize) -> f32 {
        if self.depth_noise > 0.0 {
            let h = mix64(self.noise_key.wrapping_add(0xDE97) ^ pixel as u64);
            let noisy = depth as f32 + self.depth_noise * gaussian(h);
            // A hit stays a hit.
            noisy.max(f32::MIN_POSITIVE)
        } else {
            depth as f32
        }
    }
}

fn new_frame(camera: &Camera) -> Frame {
    let pixels = camera.width as usize * camera.height as usize;
    Frame {
        width: camera.width,
        height: camera.height,
        rgb: vec![0; 3 * pixels],
        depth: vec![0.0; pixels],
        instance: vec![0; pixels],
    }
}

fn shade_empty(camera: &Camera, options: &RenderOptions) -> Frame {
    let mut frame = new_frame(camera);
    let (width, height) = (camera.width as usize, camera.height as usize);
    let sensor = Sensor::new(width, height, options);
    for row in 0..height {
        for col in 0..width {
            let i = row * width + col;
            sensor.expose(
                background(col, row),
                col,
                row,
                i,
                &mut frame.rgb[3 * i..3 * i + 3],
            );
        }
    }
    frame
}

/// The deferred pass: each pixel is shaded exactly once, from the triangle the visibility pass kept.
fn shade(
    projector: &Projector,
    camera: &Camera,
    meshes: &[&Mesh],
    visibility: &VisibilityBuffer,
    options: &RenderOptions,
) -> Frame {
    let mut frame = new_frame(camera);
    let (width, height) = (camera.width as usize, camera.height as usize);
    let sensor = Sensor::new(width, height, options);
    let textures: Vec<Texture> = meshes.iter().map(|m| Texture::new(&m.material)).collect();
    let light = normalize_or(options.light_dir, [0.0, 0.0, 1.0]);
    let ambient = if options.ambient.is_finite() {
        options.ambient.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let exposure = if options.exposure.is_finite() {
        options.exposure.clamp(0.0, 4.0)
    } else {
        1.0
    };
    // Blinn's half vector for a camera looking down from far above (the highlight's place on a body
    // barely moves over the image, so the view direction is taken as straight up).
    let half_vector = normalize_or(add(light, [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0]);
    // Triangle setups are built on first use and kept: a triangle's pixels are spread over many rows.
    let first_triangle: Vec<usize> = meshes
        .iter()
        .scan(0, |total, mesh| {
            let first = *total;
            *total += mesh.triangles.len();
            Some(first)
        })
        .collect();
    let triangle_count = meshes.iter().map(|m| m.triangles.len()).sum();
    let mut setup_slot = vec![u32::MAX; triangle_count];
    let mut setups: Vec<Option<TriangleSetup>> = Vec::new();
    for row in 0..height {
        for col in 0..width {
            let i = row * width + col;
            let mut colour = None;
            if visibility.inv_z[i] > 0.0 {
                let mesh_index = visibility.mesh[i] as usize;
                let triangle_index = visibility.triangle[i] as usize;
                let global = first_triangle[mesh_index] + triangle_index;
                if setup_slot[global] == u32::MAX {
                    setup_slot[global] = setups.len() as u32;
                    setups.push(TriangleSetup::new(
                        meshes[mesh_index],
                        triangle_index,
                        projector,
                    ));
                }
                if let Some(triangle) = &setups[setup_slot[global] as usize] {
                    let (depth, normal, uv) =
                        triangle.interpolate(col as f64 + 0.5, row as f64 + 0.5);
                    let albedo = textures[mesh_index].sample(uv);
                    let lambert = dot(normal, light).max(0.0);
                    let irradiance = exposure * (ambient + (1.0 - ambient) * lambert);
                    let sheen = textures[mesh_index].sheen();
                    let highlight = if sheen > 0.0 && lambert > 0.0 {
                        exposure * sheen * dot(normal, half_vector).max(0.0).powi(24)
                    } else {
                        0.0
                    };
                    colour = Some(albedo.map(|a| a * irradiance + highlight));
                    frame.depth[i] = sensor.depth(depth, i);
                    frame.instance[i] = meshes[mesh_index].instance;
                }
            }
            let colour = colour.unwrap_or_else(|| background(col, row));
            sensor.expose(colour, col, row, i, &mut frame.rgb[3 * i..3 * i + 3]);
        }
    }
    frame
}
