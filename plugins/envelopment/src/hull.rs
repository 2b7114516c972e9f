use tuck_api::Mask;

/// A 2-D point in image pixels.
pub type Point = [f64; 2];

fn cross(o: Point, a: Point, b: Point) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull (Andrew's monotone chain), counter-clockwise in a y-up frame, without collinear points.
/// Fewer than three distinct points give a degenerate hull (0–2 points) of area 0.
pub fn convex_hull(points: &[Point]) -> Vec<Point> {
    let mut pts: Vec<Point> = points
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<Point> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The convex hull of a mask's set pixels, using pixel corners so a single pixel has area 1. Only boundary
/// pixels of each row matter for the hull, so each row contributes its leftmost and rightmost run ends.
pub fn mask_hull(mask: &Mask) -> Vec<Point> {
    let (w, h) = (mask.width as usize, mask.height as usize);
    if mask.data.len() != w * h {
        return Vec::new();
    }
    let mut points = Vec::new();
    for y in 0..h {
        let row = &mask.data[y * w..(y + 1) * w];
        let (Some(first), Some(last)) = (
            row.iter().position(|&v| v != 0),
            row.iter().rposition(|&v| v != 0),
        ) else {
            continue;
        };
        let (x0, x1, y0, y1) = (first as f64, last as f64 + 1.0, y as f64, y as f64 + 1.0);
        points.extend_from_slice(&[[x0, y0], [x0, y1], [x1, y0], [x1, y1]]);
    }
    convex_hull(&points)
}

/// Area of a simple polygon (shoelace), always ≥ 0.
pub fn area(polygon: &[Point]) -> f64 {
    if polygon.len() < 3 {
        return 0.0;
    }
    let mut twice = 0.0;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        twice += a[0] * b[1] - b[0] * a[1];
    }
    twice.abs() / 2.0
}

/// The intersection of two convex polygons (Sutherland–Hodgman: clip `subject` by each edge of `clip`).
pub fn intersect_convex(subject: &[Point], clip: &[Point]) -> Vec<Point> {
    if subject.len() < 3 || clip.len() < 3 {
        return Vec::new();
    }
    // Orientation of the clip polygon decides which side of each edge is inside.
    let sign = if signed_area(clip) >= 0.0 { 1.0 } else { -1.0 };
    let mut out: Vec<Point> = subject.to_vec();
    for i in 0..clip.len() {
        let (a, b) = (clip[i], clip[(i + 1) % clip.len()]);
        let inside = |p: Point| sign * cross(a, b, p) >= 0.0;
        let input = std::mem::take(&mut out);
        if input.is_empty() {
            break;
        }
        for j in 0..input.len() {
            let (p, q) = (input[j], input[(j + 1) % input.len()]);
            match (inside(p), inside(q)) {
                (true, true) => out.push(q),
                (true, false) => out.push(line_hit(p, q, a, b)),
                (false, true) => {
                    out.push(line_hit(p, q, a, b));
                    out.push(q);
                }
                (false, false) => {}
            }
        }
    }
    out
}

fn signed_area(polygon: &[Point]) -> f64 {
    let mut twice = 0.0;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        twice += a[0] * b[1] - b[0] * a[1];
    }
    twice / 2.0
}

/// Where segment p–q crosses the infinite line a–b (p and q are on opposite sides).
fn line_hit(p: Point, q: Point, a: Point, b: Point) -> Point {
    let (dp, dq) = (cross(a, b, p), cross(a, b, q));
    let t = if (dp - dq).abs() > 1e-12 {
        dp / (dp - dq)
    } else {
        0.5
    };
    [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t]
}

/// The paper's envelopment amount: the share of the limb's hull area that lies inside the quilt's hull,
/// 0..=1 (0 for a degenerate limb hull).
pub fn envelopment(limb_hull: &[Point], quilt_hull: &[Point]) -> f64 {
    let limb = area(limb_hull);
    if limb <= 0.0 {
        return 0.0;
    }
    (area(&intersect_convex(limb_hull, quilt_hull)) / limb).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<Point> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn hull_drops_interior_and_collinear_points() {
        let pts = [
            [0.0, 0.0],
            [2.0, 0.0],
            [1.0, 0.0],
            [2.0, 2.0],
            [0.0, 2.0],
            [1.0, 1.0],
            [1.0, 1.0],
        ];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4);
        assert_eq!(area(&h), 4.0);
        assert!(
            convex_hull(&[[0.0, 0.0], [1.0, 1.0]]).len() == 2
                && area(&convex_hull(&[[f64::NAN, 0.0]])) == 0.0
        );
    }

    #[test]
    fn intersection_of_overlapping_squares_and_disjoint_ones() {
        let a = square(0.0, 0.0, 2.0);
        let b = square(1.0, 1.0, 2.0);
        assert!((area(&intersect_convex(&a, &b)) - 1.0).abs() < 1e-9);
        assert_eq!(area(&intersect_convex(&a, &square(5.0, 5.0, 1.0))), 0.0);
        // Clockwise clip polygons work too.
        let mut b_cw = b.clone();
        b_cw.reverse();
        assert!((area(&intersect_convex(&a, &b_cw)) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn envelopment_is_the_enclosed_share_of_the_limb() {
        let quilt = square(0.0, 0.0, 10.0);
        assert_eq!(envelopment(&square(2.0, 2.0, 2.0), &quilt), 1.0, "inside");
        assert!(
            (envelopment(&square(9.0, 2.0, 2.0), &quilt) - 0.5).abs() < 1e-9,
            "half over the edge"
        );
        assert_eq!(envelopment(&square(20.0, 2.0, 2.0), &quilt), 0.0, "outside");
        assert_eq!(envelopment(&[], &quilt), 0.0);
    }

    #[test]
    fn mask_hull_covers_the_pixels() {
        let (w, h) = (20u32, 10u32);
        let mut data = vec![0u8; (w * h) as usize];
        for y in 2..6 {
            for x in 3..9 {
                data[(y * w + x) as usize] = 1;
            }
        }
        let hull = mask_hull(&Mask {
            width: w,
            height: h,
            data,
        });
        assert_eq!(area(&hull), 24.0, "a 6×4 block of pixels");
        assert!(
            mask_hull(&Mask {
                width: 3,
                height: 3,
                data: vec![0; 4]
            })
            .is_empty(),
            "wrong size"
        );
    }
}
