//! The rigid shapes the infant's body is made of, with the distance queries the cloth collides against.

use crate::math::*;

/// A static convex shape in world coordinates (metres).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// All points within `radius` of the segment a–b (a sphere when a = b).
    Capsule { a: V3, b: V3, radius: f32 },
    /// `axes` are orthonormal world directions of the local x, y, z axes; `radii` the semi-axes along them.
    Ellipsoid {
        center: V3,
        radii: V3,
        axes: [V3; 3],
    },
}

impl Shape {
    /// Signed distance from `p` to the surface (negative inside) and the outward unit normal there.
    /// Exact for capsules; for ellipsoids the usual first-order estimate, exact on the surface and
    /// conservative nearby, which is all a collision response needs.
    pub fn distance(&self, p: V3) -> (f32, V3) {
        match self {
            Shape::Capsule { a, b, radius } => {
                let ab = sub(*b, *a);
                let len2 = dot(ab, ab);
                let t = if len2 > 0.0 {
                    (dot(sub(p, *a), ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let closest = add(*a, scale(ab, t));
                let d = sub(p, closest);
                let n = norm(d);
                (n - radius, normalize_or(d, [0.0, 0.0, 1.0]))
            }
            Shape::Ellipsoid {
                center,
                radii,
                axes,
            } => {
                let d = sub(p, *center);
                let local = [dot(d, axes[0]), dot(d, axes[1]), dot(d, axes[2])];
                let q = [
                    local[0] / radii[0],
                    local[1] / radii[1],
                    local[2] / radii[2],
                ];
                let k0 = norm(q);
                let g = [q[0] / radii[0], q[1] / radii[1], q[2] / radii[2]];
                let k1 = norm(g);
                let dist = if k1 > 1e-12 {
                    k0 * (k0 - 1.0) / k1
                } else {
                    -radii[0].min(radii[1]).min(radii[2])
                };
                let n_local = normalize_or(g, [0.0, 0.0, 1.0]);
                let n = add(
                    add(scale(axes[0], n_local[0]), scale(axes[1], n_local[1])),
                    scale(axes[2], n_local[2]),
                );
                (dist, normalize_or(n, [0.0, 0.0, 1.0]))
            }
        }
    }

    /// Axis-aligned bounds (min, max).
    pub fn aabb(&self) -> (V3, V3) {
        match self {
            Shape::Capsule { a, b, radius } => {
                let lo = [
                    a[0].min(b[0]) - radius,
                    a[1].min(b[1]) - radius,
                    a[2].min(b[2]) - radius,
                ];
                let hi = [
                    a[0].max(b[0]) + radius,
                    a[1].max(b[1]) + radius,
                    a[2].max(b[2]) + radius,
                ];
                (lo, hi)
            }
            Shape::Ellipsoid {
                center,
                radii,
                axes,
            } => {
                let mut half = [0.0f32; 3];
                for (k, h) in half.iter_mut().enumerate() {
                    *h = (0..3)
                        .map(|i| (axes[i][k] * radii[i]).powi(2))
                        .sum::<f32>()
                        .sqrt();
                }
                (sub(*center, half), add(*center, half))
            }
        }
    }

    /// The highest point of the shape.
    pub fn top_z(&self) -> f32 {
        self.aabb().1[2]
    }

    /// The lowest point of the shape.
    pub fn bottom_z(&self) -> f32 {
        self.aabb().0[2]
    }

    /// Moves the shape by `offset`.
    pub fn translated(&self, offset: V3) -> Shape {
        match self {
            Shape::Capsule { a, b, radius } => Shape::Capsule {
                a: add(*a, offset),
                b: add(*b, offset),
                radius: *radius,
            },
            Shape::Ellipsoid {
                center,
                radii,
                axes,
            } => Shape::Ellipsoid {
                center: add(*center, offset),
                radii: *radii,
                axes: *axes,
            },
        }
    }

    /// Points on the upper half of the surface (facing +z), for coverage checks from above.
    pub fn top_samples(&self, count_along: usize, count_around: usize) -> Vec<V3> {
        let mut out = Vec::new();
        match self {
            Shape::Capsule { a, b, radius } => {
                let axis = normalize_or(sub(*b, *a), [1.0, 0.0, 0.0]);
                // A horizontal direction across the capsule and the up direction perpendicular to the axis.
                let side = normalize_or(cross(axis, [0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]);
                let up = normalize_or(cross(side, axis), [0.0, 0.0, 1.0]);
                for i in 0..count_along {
                    let t = (i as f32 + 0.5) / count_along as f32;
                    let c = lerp(*a, *b, t);
                    for j in 0..count_around {
                        // Angles across the upper half, from one side over the top to the other.
                        let phi = std::f32::consts::PI * (j as f32 + 0.5) / count_around as f32;
                        let dir = add(scale(side, phi.cos()), scale(up, phi.sin()));
                        out.push(add(c, scale(dir, *radius)));
                    }
                }
            }
            Shape::Ellipsoid {
                center,
                radii,
                axes,
            } => {
                for i in 0..count_along {
                    for j in 0..count_around {
                        let theta =
                            std::f32::consts::FRAC_PI_2 * (i as f32 + 0.5) / count_along as f32;
                        let phi = std::f32::consts::TAU * (j as f32 + 0.5) / count_around as f32;
                        let unit = [
                            theta.sin() * phi.cos(),
                            theta.sin() * phi.sin(),
                            theta.cos(),
                        ];
                        // `unit` is in a frame whose z is world up; map it onto the ellipsoid surface.
                        let mut p = *center;
                        for k in 0..3 {
                            let local_k = dot(unit, axes[k]) * radii[k];
                            p = add(p, scale(axes[k], local_k));
                        }
                        let (d, n) = self.distance(p);
                        out.push(sub(p, scale(n, d)));
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const AXES: [V3; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    #[test]
    fn capsule_distance_is_exact() {
        let c = Shape::Capsule {
            a: [0.0, 0.0, 0.0],
            b: [1.0, 0.0, 0.0],
            radius: 0.1,
        };
        let (d, n) = c.distance([0.5, 0.0, 0.3]);
        assert!((d - 0.2).abs() < 1e-6 && (n[2] - 1.0).abs() < 1e-6);
        let (d, _) = c.distance([1.5, 0.0, 0.0]);
        assert!((d - 0.4).abs() < 1e-6);
        assert!(c.distance([0.2, 0.0, 0.0]).0 < 0.0);
    }

    #[test]
    fn ellipsoid_distance_is_exact_on_the_axes_and_signed() {
        let e = Shape::Ellipsoid {
            center: [0.0, 0.0, 0.0],
            radii: [0.2, 0.1, 0.05],
            axes: AXES,
        };
        let (d, n) = e.distance([0.0, 0.0, 0.05]);
        assert!(d.abs() < 1e-6 && (n[2] - 1.0).abs() < 1e-6);
        let (d, _) = e.distance([0.3, 0.0, 0.0]);
        assert!((d - 0.1).abs() < 0.03, "{d}");
        assert!(e.distance([0.0, 0.0, 0.0]).0 < 0.0);
        let (lo, hi) = e.aabb();
        assert!((hi[0] - 0.2).abs() < 1e-6 && (lo[2] + 0.05).abs() < 1e-6);
    }

    #[test]
    fn top_samples_lie_on_the_upper_surface() {
        for s in [
            Shape::Capsule {
                a: [0.0, 0.0, 0.1],
                b: [0.2, 0.1, 0.1],
                radius: 0.03,
            },
            Shape::Ellipsoid {
                center: [0.0, 0.0, 0.1],
                radii: [0.1, 0.15, 0.06],
                axes: AXES,
            },
        ] {
            let samples = s.top_samples(6, 6);
            assert_eq!(samples.len(), 36);
            for p in samples {
                assert!(s.distance(p).0.abs() < 2e-3, "{p:?}");
                assert!(p[2] >= 0.1 - 1e-4, "upper half only: {p:?}");
            }
        }
    }
}
