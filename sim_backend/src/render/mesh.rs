//! Triangle meshes and the builders for the scene's surfaces: body shapes, the cloth grid and flat quads.

use super::material::Material;
use crate::geometry::Shape;
use crate::math::*;
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// An indexed triangle mesh in world coordinates (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    /// Per vertex, unit length.
    pub normals: Vec<[f32; 3]>,
    /// Texture coordinates; their meaning depends on the material.
    pub uvs: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
    /// Written to the instance buffer wherever this mesh is the visible surface.
    pub instance: u8,
    pub material: Material,
}

impl Mesh {
    fn empty(instance: u8, material: Material) -> Mesh {
        Mesh {
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            triangles: Vec::new(),
            instance,
            material,
        }
    }

    /// Adds a triangle wound counter-clockwise around its vertex normals (so face and vertex normals
    /// agree), dropping it when it has no area (e.g. at a pole, where a ring collapses to a point).
    fn push_oriented(&mut self, [i0, i1, i2]: [u32; 3]) {
        let p = |i: u32| self.positions[i as usize];
        let face = cross(sub(p(i1), p(i0)), sub(p(i2), p(i0)));
        let twice_area = norm(face);
        if twice_area.is_nan() || twice_area <= 1e-12 {
            return;
        }
        let n = |i: u32| self.normals[i as usize];
        let normal_sum = add(add(n(i0), n(i1)), n(i2));
        if dot(face, normal_sum) < 0.0 {
            self.triangles.push([i0, i2, i1]);
        } else {
            self.triangles.push([i0, i1, i2]);
        }
    }

    /// Joins consecutive rings of `ring_len` vertices (stored ring after ring) with triangles.
    fn stitch_rings(&mut self, ring_count: usize, ring_len: usize) {
        for r in 0..ring_count.saturating_sub(1) {
            for c in 0..ring_len.saturating_sub(1) {
                let at = |rr: usize, cc: usize| (rr * ring_len + cc) as u32;
                let (a, b) = (at(r, c), at(r, c + 1));
                let (d, e) = (at(r + 1, c), at(r + 1, c + 1));
                self.push_oriented([a, b, e]);
                self.push_oriented([a, e, d]);
            }
        }
    }
}

/// Two unit vectors perpendicular to `axis` and to each other.
fn perpendicular_frame(axis: V3) -> (V3, V3) {
    let helper = if axis[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = normalize_or(cross(axis, helper), [0.0, 1.0, 0.0]);
    let e2 = normalize_or(cross(axis, e1), [0.0, 0.0, 1.0]);
    (e1, e2)
}

/// Direction at latitude `phi` (−π/2..π/2) and longitude `theta` about `axis`, with exact poles so the
/// collapsed pole rings produce exactly zero-area (dropped) triangles.
fn sphere_direction(phi: f32, theta: f32, axis: V3, e1: V3, e2: V3) -> V3 {
    if phi <= -FRAC_PI_2 {
        return scale(axis, -1.0);
    }
    if phi >= FRAC_PI_2 {
        return axis;
    }
    let around = add(scale(e1, theta.cos()), scale(e2, theta.sin()));
    add(scale(around, phi.cos()), scale(axis, phi.sin()))
}

/// Tessellates a body shape with outward normals. Capsule: a cylinder closed by two hemispheres (a sphere
/// when a = b); ellipsoid: a UV sphere mapped through its radii and axes. `segments` (at least 3) is the
/// number of divisions around; latitudes are spaced to match. uv are metres along the surface, roughly:
/// u around the axis, v along it. The longitude seam duplicates its vertices so uv stay continuous.
pub fn tessellate(shape: &Shape, segments: usize, instance: u8, material: Material) -> Mesh {
    let segments = segments.max(3);
    let ring_len = segments + 1;
    let mut mesh = Mesh::empty(instance, material);
    match shape {
        Shape::Capsule { a, b, radius } => {
            let length = norm(sub(*b, *a));
            let axis = normalize_or(sub(*b, *a), [0.0, 0.0, 1.0]);
            let (e1, e2) = perpendicular_frame(axis);
            let steps = (segments / 4).max(2);
            // Rings from the pole beyond `a`, over the hemisphere to its equator, then from `b`'s equator
            // to the pole beyond `b`; the quads between the two equators are the cylinder.
            let mut rings: Vec<(V3, f32, f32)> = Vec::new(); // (centre, latitude, arc length along)
            for k in 0..=steps {
                let phi = -FRAC_PI_2 + FRAC_PI_2 * k as f32 / steps as f32;
                rings.push((*a, phi, (phi + FRAC_PI_2) * radius));
            }
            for k in 0..=steps {
                let phi = FRAC_PI_2 * k as f32 / steps as f32;
                rings.push((*b, phi, FRAC_PI_2 * radius + length + phi * radius));
            }
            for &(centre, phi, along) in &rings {
                for c in 0..ring_len {
                    let theta = TAU * c as f32 / segments as f32;
                    let dir = sphere_direction(phi, theta, axis, e1, e2);
                    mesh.positions.push(add(centre, scale(dir, *radius)));
                    mesh.normals.push(dir);
                    mesh.uvs.push([theta * radius, along]);
                }
            }
            mesh.stitch_rings(rings.len(), ring_len);
        }
        Shape::Ellipsoid {
            center,
            radii,
            axes,
        } => {
            let steps = (segments / 2).max(2);
            let equatorial = 0.5 * (radii[0] + radii[1]);
            for k in 0..=steps {
                let phi = -FRAC_PI_2 + PI * k as f32 / steps as f32;
                for c in 0..ring_len {
                    let theta = TAU * c as f32 / segments as f32;
                    // Unit sphere in the ellipsoid's local frame, local z as the polar axis.
                    let d = sphere_direction(
                        phi,
                        theta,
                        [0.0, 0.0, 1.0],
                        [1.0, 0.0, 0.0],
                        [0.0, 1.0, 0.0],
                    );
                    let mut p = *center;
                    let mut n = [0.0; 3];
                    for i in 0..3 {
                        p = add(p, scale(axes[i], radii[i] * d[i]));
                        // The gradient of the implicit form: the normal scales by 1/radius.
                        let inv_r = if radii[i].abs() > 1e-9 {
                            1.0 / radii[i]
                        } else {
                            0.0
                        };
                        n = add(n, scale(axes[i], d[i] * inv_r));
                    }
                    mesh.positions.push(p);
                    mesh.normals.push(normalize_or(n, [0.0, 0.0, 1.0]));
                    mesh.uvs
                        .push([theta * equatorial, (phi + FRAC_PI_2) * radii[2]]);
                }
            }
            mesh.stitch_rings(steps + 1, ring_len);
        }
    }
    mesh
}

/// The cloth: an n×n particle grid, positions row-major (index i·n + j), giving 2(n−1)² triangles (zero-area
/// ones included: the renderer skips them, and callers may rely on the count). Per-vertex normals are the
/// area-weighted face normals of the current surface, oriented along (p[i][j+1] − p[i][j]) × (p[i+1][j] −
/// p[i][j]) — upward when j runs along +x and i along +y. uv = (j/(n−1), i/(n−1)).
/// Fewer than n² positions, or n < 2, give a mesh without triangles.
pub fn grid_mesh(positions: &[[f32; 3]], n: usize, instance: u8, material: Material) -> Mesh {
    let mut mesh = Mesh::empty(instance, material);
    let count = n.saturating_mul(n);
    if n < 2 || positions.len() < count || count > u32::MAX as usize {
        mesh.positions = positions.to_vec();
        mesh.normals = vec![[0.0, 0.0, 1.0]; positions.len()];
        mesh.uvs = vec![[0.0, 0.0]; positions.len()];
        return mesh;
    }
    mesh.positions = positions[..count].to_vec();
    let last = (n - 1) as f32;
    mesh.uvs = (0..count)
        .map(|k| [(k % n) as f32 / last, (k / n) as f32 / last])
        .collect();
    mesh.triangles.reserve(2 * (n - 1) * (n - 1));
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let v00 = (i * n + j) as u32;
            let v01 = v00 + 1;
            let v10 = v00 + n as u32;
            let v11 = v10 + 1;
            mesh.triangles.push([v00, v01, v11]);
            mesh.triangles.push([v00, v11, v10]);
        }
    }
    // Unnormalised face normals have length 2·area, which is the weighting wanted.
    let mut sums = vec![[0.0f32; 3]; count];
    for t in &mesh.triangles {
        let p = |k: usize| mesh.positions[t[k] as usize];
        let face = cross(sub(p(1), p(0)), sub(p(2), p(0)));
        if !face.iter().all(|x| x.is_finite()) {
            continue;
        }
        for &v in t {
            sums[v as usize] = add(sums[v as usize], face);
        }
    }
    mesh.normals = sums
        .into_iter()
        .map(|s| normalize_or(s, [0.0, 0.0, 1.0]))
        .collect();
    mesh
}

/// A flat quad from four corners in order (a non-planar quad is split along corners 0–2). All vertices
/// share the quad's Newell normal, oriented by the corner order (counter-clockwise seen from the front).
/// uv are metres: u along corner 0→1, v perpendicular to it toward corner 3.
pub fn quad_mesh(corners: [[f32; 3]; 4], instance: u8, material: Material) -> Mesh {
    let mut newell = [0.0f32; 3];
    for k in 0..4 {
        let p = corners[k];
        let q = corners[(k + 1) % 4];
        newell = add(
            newell,
            [
                (p[1] - q[1]) * (p[2] + q[2]),
                (p[2] - q[2]) * (p[0] + q[0]),
                (p[0] - q[0]) * (p[1] + q[1]),
            ],
        );
    }
    let normal = normalize_or(newell, [0.0, 0.0, 1.0]);
    let u_axis = normalize_or(sub(corners[1], corners[0]), [1.0, 0.0, 0.0]);
    let v_axis = normalize_or(cross(normal, u_axis), [0.0, 1.0, 0.0]);
    let uvs = corners
        .iter()
        .map(|&c| {
            let d = sub(c, corners[0]);
            [dot(d, u_axis), dot(d, v_axis)]
        })
        .collect();
    Mesh {
        positions: corners.to_vec(),
        normals: vec![normal; 4],
        uvs,
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        instance,
        material,
    }
}
