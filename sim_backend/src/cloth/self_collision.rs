//! Vertex–triangle self-collision: a vertex stays `thickness` away from every triangle that is not its
//! grid neighbour, on the side it came from, so a folded layer rests on the one below and never passes
//! through it. Candidate pairs are found with a uniform grid every few substeps, with a margin for the motion
//! in between.

use crate::math::*;

/// How far any particle may move over `interval` substeps at the current speeds (capped: faster particles are
/// rare and the contact pass still sees them next time).
pub(super) fn motion_margin(vel: &[V3], dt: f32, interval: usize) -> f32 {
    let vmax = vel
        .iter()
        .map(|v| dot(*v, *v))
        .fold(0.0f32, f32::max)
        .sqrt()
        .min(3.0);
    vmax * dt * interval as f32
}

/// (vertex, triangle) pairs closer than `radius`, excluding a vertex's own neighbourhood (grid distance ≤ 2
/// from any corner, which is flat or gently curved cloth, not a second layer).
///
/// Vertices are bucketed in a dense grid over x–y (a counting sort): the cloth is thin in z, so a 2-D grid of
/// cells at least one edge long keeps buckets small and queries O(1).
pub(super) fn candidates(
    pos: &[V3],
    triangles: &[[u32; 3]],
    n: usize,
    radius: f32,
) -> Vec<(u32, u32)> {
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for p in pos {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
        return Vec::new();
    }
    // Cells about one rest edge wide, fewer when the cloth is spread far (bounded memory).
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3);
    let cell = (extent / n as f32).max(radius).max(extent / 256.0);
    let cols = ((hi[0] - lo[0]) / cell) as usize + 1;
    let rows = ((hi[1] - lo[1]) / cell) as usize + 1;
    let cell_of = |x: f32, y: f32| -> (usize, usize) {
        let cx = (((x - lo[0]) / cell) as isize).clamp(0, cols as isize - 1) as usize;
        let cy = (((y - lo[1]) / cell) as isize).clamp(0, rows as isize - 1) as usize;
        (cx, cy)
    };
    // Each bucket entry carries the vertex's grid coordinates, so the neighbourhood test needs no division.
    #[derive(Clone, Copy, Default)]
    struct Entry {
        vertex: u32,
        i: i32,
        j: i32,
    }
    let mut start = vec![0u32; cols * rows + 1];
    let cells: Vec<usize> = pos
        .iter()
        .map(|p| {
            let (cx, cy) = cell_of(p[0], p[1]);
            cy * cols + cx
        })
        .collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 1..start.len() {
        start[c] += start[c - 1];
    }
    let mut fill = start.clone();
    let mut bucket = vec![Entry::default(); pos.len()];
    for (k, &c) in cells.iter().enumerate() {
        let slot = &mut fill[c];
        bucket[*slot as usize] = Entry {
            vertex: k as u32,
            i: (k / n) as i32,
            j: (k % n) as i32,
        };
        *slot += 1;
    }
    let mut pairs = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        let (a, b, c) = (
            pos[tri[0] as usize],
            pos[tri[1] as usize],
            pos[tri[2] as usize],
        );
        let zlo = a[2].min(b[2]).min(c[2]) - radius;
        let zhi = a[2].max(b[2]).max(c[2]) + radius;
        let (x0, y0) = cell_of(
            a[0].min(b[0]).min(c[0]) - radius,
            a[1].min(b[1]).min(c[1]) - radius,
        );
        let (x1, y1) = cell_of(
            a[0].max(b[0]).max(c[0]) + radius,
            a[1].max(b[1]).max(c[1]) + radius,
        );
        // The triangle's corners span a 2×2 block of the grid: (i0..=i0+1, j0..=j0+1).
        let i0 = (tri.iter().map(|&v| v as usize / n).min().unwrap_or(0)) as i32;
        let j0 = (tri.iter().map(|&v| v as usize % n).min().unwrap_or(0)) as i32;
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                let cell_index = cy * cols + cx;
                for e in &bucket[start[cell_index] as usize..start[cell_index + 1] as usize] {
                    // Within two grid steps of any corner: the vertex's own neighbourhood.
                    if e.i >= i0 - 2 && e.i <= i0 + 3 && e.j >= j0 - 2 && e.j <= j0 + 3 {
                        continue;
                    }
                    let p = pos[e.vertex as usize];
                    if p[2] < zlo || p[2] > zhi {
                        continue;
                    }
                    // Only a vertex that is (nearly) over the triangle's interior can be pushed by it.
                    let over = projected_barycentric(p, a, b, c)
                        .is_some_and(|w| w.iter().all(|&x| x > -0.25));
                    if over && point_triangle_distance(p, a, b, c).0 < radius {
                        pairs.push((e.vertex, t as u32));
                    }
                }
            }
        }
    }
    pairs
}

/// Distance from `p` to triangle abc and the barycentric weights of the closest point.
pub(crate) fn point_triangle_distance(p: V3, a: V3, b: V3, c: V3) -> (f32, [f32; 3]) {
    // Ericson, Real-Time Collision Detection, 5.1.5.
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    let bary = if d1 <= 0.0 && d2 <= 0.0 {
        [1.0, 0.0, 0.0]
    } else {
        let bp = sub(p, b);
        let d3 = dot(ab, bp);
        let d4 = dot(ac, bp);
        let cp = sub(p, c);
        let d5 = dot(ab, cp);
        let d6 = dot(ac, cp);
        let vc = d1 * d4 - d3 * d2;
        let vb = d5 * d2 - d1 * d6;
        let va = d3 * d6 - d5 * d4;
        if d3 >= 0.0 && d4 <= d3 {
            [0.0, 1.0, 0.0]
        } else if d6 >= 0.0 && d5 <= d6 {
            [0.0, 0.0, 1.0]
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            [1.0 - v, v, 0.0]
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            [1.0 - w, 0.0, w]
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            [0.0, 1.0 - w, w]
        } else {
            let denom = 1.0 / (va + vb + vc);
            let v = vb * denom;
            let w = vc * denom;
            [1.0 - v - w, v, w]
        }
    };
    let q = blend([a, b, c], bary);
    (norm(sub(p, q)), bary)
}

/// Barycentric weights of the projection of `p` onto the plane of abc; `None` for a degenerate triangle.
fn projected_barycentric(p: V3, a: V3, b: V3, c: V3) -> Option<[f32; 3]> {
    let v0 = sub(b, a);
    let v1 = sub(c, a);
    let v2 = sub(p, a);
    let d00 = dot(v0, v0);
    let d01 = dot(v0, v1);
    let d11 = dot(v1, v1);
    let d20 = dot(v2, v0);
    let d21 = dot(v2, v1);
    let denom = d00 * d11 - d01 * d01;
    if denom.abs() < 1e-18 {
        return None;
    }
    let v = (d11 * d20 - d01 * d21) / denom;
    let w = (d00 * d21 - d01 * d20) / denom;
    Some([1.0 - v - w, v, w])
}

/// A vertex whose frustration count reaches this is let through until it calms down (see `resolve`).
pub(super) const FRUSTRATED: u8 = 40;

/// Per-vertex bookkeeping kept between substeps.
#[derive(Clone, Default)]
pub(super) struct Scratch {
    /// Moved by a self-contact this substep (its motion gets damped).
    pub touched: Vec<bool>,
    /// How persistently contacts have had to push it (see `resolve`).
    pub frustration: Vec<u8>,
}

/// How self-contacts respond.
#[derive(Clone, Copy)]
pub(super) struct Response {
    pub thickness: f32,
    pub friction: f32,
    /// Most stale overlap removed per substep, metres.
    pub max_depenetration: f32,
}

/// Resolves the candidate pairs; marks every particle it moved in `touched`.
pub(super) fn resolve(
    pos: &mut [V3],
    prev: &[V3],
    w: &[f32],
    pairs: &[(u32, u32)],
    triangles: &[[u32; 3]],
    response: &Response,
    scratch: &mut Scratch,
) {
    let Scratch {
        touched,
        frustration,
    } = scratch;
    let Response {
        thickness,
        friction,
        max_depenetration,
    } = *response;
    for &(v, t) in pairs {
        let v = v as usize;
        if frustration[v] >= FRUSTRATED {
            continue;
        }
        let tri = triangles[t as usize].map(|k| k as usize);
        let (a, b, c) = (pos[tri[0]], pos[tri[1]], pos[tri[2]]);
        let normal = cross(sub(b, a), sub(c, a));
        let area2 = norm(normal);
        if area2 < 1e-12 {
            continue;
        }
        let normal = scale(normal, 1.0 / area2);
        // Only a vertex over the triangle's interior (its projection inside, with a sliver of tolerance so
        // shared edges are covered) is pushed along the normal; a vertex beside it belongs to a neighbour.
        let Some(bary) = projected_barycentric(pos[v], a, b, c) else {
            continue;
        };
        if bary.iter().any(|&x| x < -1e-3) {
            continue;
        }
        // The side the vertex was on at the start of the substep decides where it belongs.
        let prev_tri = tri.map(|k| prev[k]);
        let prev_q = blend(prev_tri, bary);
        let prev_normal = normalize_or(
            cross(sub(prev_tri[1], prev_tri[0]), sub(prev_tri[2], prev_tri[0])),
            normal,
        );
        let prev_gap = dot(sub(prev[v], prev_q), prev_normal);
        let side = if prev_gap >= 0.0 { 1.0 } else { -1.0 };
        let n = scale(normal, side);
        let q = blend([a, b, c], bary);
        let gap = dot(sub(pos[v], q), n);
        if gap >= thickness {
            continue;
        }
        // Stacking: under gravity the lower layer carries the upper one, so it is made heavier in this contact
        // (and immovable where the mattress backs it). Splitting the push by true masses would let the ground
        // undo the lower layer's share every substep and leave the upper vertex sinking forever.
        let ground = thickness * 1.05;
        let (vertex_scale, corner_scale) = if n[2] > 0.5 {
            (1.0, 0.2)
        } else if n[2] < -0.5 {
            (0.2, 1.0)
        } else {
            (1.0, 1.0)
        };
        let wv = w[v]
            * if n[2] < -0.5 && pos[v][2] <= ground {
                0.0
            } else {
                vertex_scale
            };
        let wc = tri.map(|k| {
            w[k] * if n[2] > 0.5 && pos[k][2] <= ground {
                0.0
            } else {
                corner_scale
            }
        });
        let wsum =
            wv + bary[0] * bary[0] * wc[0] + bary[1] * bary[1] * wc[1] + bary[2] * bary[2] * wc[2];
        if wsum == 0.0 {
            continue;
        }
        let depth = thickness - gap;
        // The overlap this substep's motion caused is stopped at once (inelastically). Overlap that was
        // already there when the substep began is worked off at a bounded speed, as rigid-body engines do with
        // a maximum depenetration velocity: pushing it all out at once would launch a vertex jammed between
        // layers at every substep — energy from nowhere.
        let stale = (thickness - prev_gap.abs()).clamp(0.0, depth);
        // A push longer than a layer's thickness is a tunnelling the substep could not prevent; capping it
        // keeps one bad contact from launching the cloth (at most thickness/dt of velocity gained).
        let push = ((depth - stale) + stale.min(max_depenetration)).min(thickness);
        let lambda = push / wsum;
        // A vertex that keeps needing big pushes is wedged: the cloth around it demands a crossing (left by
        // an edge–edge pass this test cannot see). Letting it through beats pumping energy into the fold.
        if push > 0.5 * thickness {
            frustration[v] = frustration[v].saturating_add(3);
        }
        pos[v] = add(pos[v], scale(n, wv * lambda));
        touched[v] = true;
        for (k, &corner) in tri.iter().enumerate() {
            pos[corner] = sub(pos[corner], scale(n, wc[k] * bary[k] * lambda));
            touched[corner] = true;
        }
        // Coulomb friction on the slip between the vertex and the triangle under it, shared by the same
        // weights as the push: a layer sliding over a vertex pinned on the mattress is held too.
        if friction > 0.0 {
            let tri_motion = blend(tri.map(|k| sub(pos[k], prev[k])), bary);
            let slip = sub(sub(pos[v], prev[v]), tri_motion);
            let tangential = sub(slip, scale(n, dot(slip, n)));
            let length = norm(tangential);
            if length > 0.0 {
                let l = length.min(friction * push) / (length * wsum);
                pos[v] = sub(pos[v], scale(tangential, wv * l));
                for (k, &corner) in tri.iter().enumerate() {
                    pos[corner] = add(pos[corner], scale(tangential, wc[k] * bary[k] * l));
                }
            }
        }
    }
}
