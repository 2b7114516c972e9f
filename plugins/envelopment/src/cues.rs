//! The per-limb cues the recognition weighs beside the paper's envelopment: how high a limb stands above
//! the quilt around it (depth), whether quilt lies on both sides of a leg, edge contacts, the gap from a
//! hand or foot to the quilt, the limb's lowest point.

use crate::hull::Point;
use crate::recognition::{inside, LimbCheck};
use crate::recognize::empty_mask;
use crate::recognize::RecognizeParams;
use tuck_api::{DepthImage, Keypoints, Limb, Mask};
use tuck_segment::SupportPlane;

/// Pixels from the limb's nearest seen hand or foot keypoint ([`Limb::end_keypoints`]) to the nearest
/// pixel of `mask`, searched out to `cap`; `None` when no such keypoint is seen or nothing lies within
/// `cap`. A logged cue: a pull often leaves the quilt's edge just under a hand's or foot's rim.
pub fn end_gap_px(
    kp: &Keypoints,
    limb: Limb,
    mask: &Mask,
    min_score: f32,
    cap: f64,
) -> Option<f64> {
    let (w, h) = (mask.width as i64, mask.height as i64);
    let r = cap.ceil() as i64;
    limb.end_keypoints()
        .filter_map(|k| kp.seen(k, min_score))
        .filter_map(|[x, y]| {
            let (cx, cy) = (x.floor() as i64, y.floor() as i64);
            let mut best: Option<f64> = None;
            for py in (cy - r).max(0)..(cy + r + 1).min(h) {
                for px in (cx - r).max(0)..(cx + r + 1).min(w) {
                    if mask.data.get((py * w + px) as usize) != Some(&0) {
                        let d =
                            ((px as f64 + 0.5 - x).powi(2) + (py as f64 + 0.5 - y).powi(2)).sqrt();
                        if d <= cap && best.is_none_or(|b| d < b) {
                            best = Some(d);
                        }
                    }
                }
            }
            best
        })
        .reduce(f64::min)
}

/// Whether the limb's middle joint (elbow, knee) is hidden while the joint after it (wrist, ankle) is
/// seen: the limb's visible part starts where something, mostly the quilt, ends over it.
pub(crate) fn emerges_from_under(kp: &Keypoints, limb: Limb, min_score: f32) -> bool {
    let (middle, end) = limb.middle_and_end();
    kp.seen(middle, min_score).is_none() && kp.seen(end, min_score).is_some()
}

/// The bones a limb's side is walked along: upper arm, forearm, hand; thigh, shin, foot (hidden ends at
/// the model's guesses).
pub(crate) fn limb_bones(limb: Limb) -> &'static [(usize, usize)] {
    match limb {
        Limb::LeftArm => &[(5, 7), (7, 9), (9, 100)],
        Limb::RightArm => &[(6, 8), (8, 10), (10, 121)],
        Limb::LeftLeg => &[(11, 13), (13, 15), (15, 17)],
        Limb::RightLeg => &[(12, 14), (14, 16), (16, 20)],
    }
}

/// How many places along the limb's bones (every `limb_radius_px`, where the limb itself is seen) have
/// the quilt against the limb's outline on either side, lying flat on the mattress (at most
/// `edge_contact_m` high). Walks out from the bone, square to it, to the first pixel off the infant; the
/// quilt must be there or within two pixels beyond (the masks' edges need not meet).
pub(crate) fn edge_contacts(
    kp: &Keypoints,
    limb: Limb,
    infant: &Mask,
    quilt: &Mask,
    depth: &DepthImage,
    plane: &SupportPlane,
    params: &RecognizeParams,
) -> usize {
    let step = params.limb_radius_px.max(2.0);
    let reach = (2.0 * params.limb_radius_px).ceil() as usize;
    let low_quilt = |q: Point| {
        inside(quilt, q)
            && !inside(infant, q)
            && height_at(depth, plane, q).is_some_and(|h| h <= params.edge_contact_m)
    };
    let mut count = 0;
    for &(a, b) in limb_bones(limb) {
        let (Some(a), Some(b)) = (kp.seen(a, f32::MIN_POSITIVE), kp.seen(b, f32::MIN_POSITIVE))
        else {
            continue;
        };
        let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        if length < 1.0 {
            continue;
        }
        let normal = [-(b[1] - a[1]) / length, (b[0] - a[0]) / length];
        let n = (length / step).ceil().clamp(1.0, 64.0) as usize;
        for k in 0..n {
            let t = (k as f64 + 0.5) / n as f64;
            let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
            if !inside(infant, p) || inside(quilt, p) {
                continue;
            }
            let touched = [1.0, -1.0].iter().any(|&side| {
                let at = |d: f64| [p[0] + side * normal[0] * d, p[1] + side * normal[1] * d];
                let Some(edge) = (1..=reach).find(|&d| !inside(infant, at(d as f64))) else {
                    return false;
                };
                (edge..edge + 3).any(|d| low_quilt(at(d as f64)))
            });
            count += usize::from(touched);
        }
    }
    count
}

/// Extra places to measure a limb's lift: along its bones (elbow → wrist → hand, knee → ankle → toes)
/// every few pixels, where the infant mask says the limb is, using the model's guesses for hidden ends. A
/// forearm lying on the quilt's edge may show only its wrist as a keypoint, and the quilt bunched against
/// it there; halfway down the forearm it stands clear.
pub(crate) fn along_limb(
    kp: &Keypoints,
    limb: Limb,
    infant: &Mask,
    params: &RecognizeParams,
) -> Vec<Point> {
    // Elbow → wrist → hand, knee → ankle → toes.
    let bones = &limb_bones(limb)[1..];
    let step = params.limb_radius_px.max(2.0);
    let mut out = Vec::new();
    for &(a, b) in bones {
        let (Some(a), Some(b)) = (kp.seen(a, f32::MIN_POSITIVE), kp.seen(b, f32::MIN_POSITIVE))
        else {
            continue;
        };
        let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (length / step).ceil().clamp(1.0, 64.0) as usize;
        for k in 1..n {
            let t = k as f64 / n as f64;
            let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
            if inside(infant, p) {
                out.push(p);
            }
        }
    }
    out
}

/// The decision per limb: case 1 excludes; then the hull test and the local cue (depth when the frame has
/// it, else the quilt around the limb). `flanked`: quilt on two opposite sides of the limb (see
/// [`RecognizeParams::both_sides`]); `hand_at_edge`: with depth, passes the hull test (see
/// [`RecognizeParams::hand_at_edge_px`]).
pub(crate) fn interferes(
    check: &LimbCheck,
    support: f64,
    lift: Option<f64>,
    flanked: bool,
    has_depth: bool,
    hand_at_edge: bool,
    params: &RecognizeParams,
) -> bool {
    if check.inside_quilt && !(has_depth && params.depth_overrides_inside) {
        return false;
    }
    if has_depth {
        let leg = matches!(check.limb, Limb::LeftLeg | Limb::RightLeg);
        (check.envelopment >= params.depth_envelopment_threshold || hand_at_edge)
            && lift.is_some_and(|l| l >= params.min_lift_m)
            && support >= params.depth_min_support
            && (flanked || !(params.both_sides && leg))
    } else {
        check.envelopment >= params.envelopment_threshold && support >= params.min_support
    }
}

/// With depth, the quilt's positive prompts must lie on something raised off the mattress: an axis point on
/// the bare mattress (the quilt pulled off the body's line) would make the segmenter take the bed for the
/// quilt. When none of the axis points is raised, the quilt is looked for where it is: raised pixels off the
/// infant, on a lattice of `interval_px`.
pub(crate) fn quilt_points_on_something(
    axis_out: &[Point],
    depth: &DepthImage,
    plane: &SupportPlane,
    infant: &Mask,
    params: &RecognizeParams,
) -> Vec<Point> {
    let raised =
        |p: Point| height_at(depth, plane, p).is_some_and(|h| h >= params.min_quilt_height_m);
    let kept: Vec<Point> = axis_out.iter().copied().filter(|&p| raised(p)).collect();
    if !kept.is_empty() {
        return kept;
    }
    let step = params.interval_px.max(2.0);
    let mut out = Vec::new();
    let mut y = step / 2.0;
    while y < f64::from(depth.height) {
        let mut x = step / 2.0;
        while x < f64::from(depth.width) {
            let p = [x, y];
            // Off the infant with a margin, so a limb's edge does not seed the quilt.
            let near_infant = [
                (-step, 0.0),
                (step, 0.0),
                (0.0, -step),
                (0.0, step),
                (0.0, 0.0),
            ]
            .iter()
            .any(|(dx, dy)| inside(infant, [x + dx, y + dy]));
            if !near_infant && raised(p) {
                out.push(p);
            }
            x += step;
        }
        y += step;
    }
    out
}

pub(crate) fn height_at(depth: &DepthImage, plane: &SupportPlane, p: Point) -> Option<f64> {
    let (x, y) = (p[0].floor(), p[1].floor());
    if x < 0.0 || y < 0.0 || x >= f64::from(depth.width) || y >= f64::from(depth.height) {
        return None;
    }
    let d = *depth
        .data
        .get(y as usize * depth.width as usize + x as usize)?;
    if !(d.is_finite() && d > 0.0) {
        return None;
    }
    plane
        .height(p[0] as f32, p[1] as f32, d)
        .map(f64::from)
        .filter(|h| h.is_finite())
}

/// How far the surface at `p` stands above the median quilt height on a ring of `radius` around it:
/// a limb lying on the quilt stands out by its thickness, one under it (the quilt draped over) hardly.
/// `None` when the ring sees no quilt or the depth there is missing.
pub fn lift_above_quilt(
    p: Point,
    depth: &DepthImage,
    plane: &SupportPlane,
    infant: &Mask,
    quilt: &Mask,
    radius: f64,
) -> Option<f64> {
    let here = height_at(depth, plane, p)?;
    let mut ring: Vec<f64> = (0..24)
        .filter_map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 24.0;
            let q = [p[0] + radius * a.cos(), p[1] + radius * a.sin()];
            (inside(quilt, q) && !inside(infant, q))
                .then(|| height_at(depth, plane, q))
                .flatten()
        })
        .collect();
    if ring.is_empty() {
        return None;
    }
    ring.sort_by(f64::total_cmp);
    Some(here - ring[ring.len() / 2])
}

/// Per point, the infant pixel within `radius` of it standing highest above the mattress (none when
/// `radius` is 0 or no infant pixel is near): where the limb the point belongs to most likely lies.
pub(crate) fn snap_to_top(
    points: &[Point],
    depth: &DepthImage,
    plane: &SupportPlane,
    infant: &Mask,
    radius: f64,
) -> Vec<Point> {
    if radius <= 0.0 {
        return Vec::new();
    }
    let r = radius.ceil() as i64;
    points
        .iter()
        .filter_map(|p| {
            let (cx, cy) = (p[0].floor() as i64, p[1].floor() as i64);
            let mut best: Option<(f64, Point)> = None;
            for y in cy - r..=cy + r {
                for x in cx - r..=cx + r {
                    let q = [x as f64 + 0.5, y as f64 + 0.5];
                    if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) > radius * radius
                        || !inside(infant, q)
                    {
                        continue;
                    }
                    if let Some(h) = height_at(depth, plane, q) {
                        if best.is_none_or(|(b, _)| h > b) {
                            best = Some((h, q));
                        }
                    }
                }
            }
            best.map(|(_, q)| q)
        })
        .collect()
}

pub(crate) fn empty_like(m: &Mask) -> Mask {
    empty_mask(m.width, m.height)
}

/// Share of quilt among the non-infant pixels on rings of `radius` around `points`; 1 when the rings see
/// nothing but infant (no evidence either way).
pub fn quilt_support(points: &[Point], infant: &Mask, quilt: &Mask, radius: f64) -> f64 {
    let (mut quilt_hits, mut seen) = (0usize, 0usize);
    for p in points {
        for k in 0..24 {
            let a = std::f64::consts::TAU * k as f64 / 24.0;
            let q = [p[0] + radius * a.cos(), p[1] + radius * a.sin()];
            let in_image = q[0] >= 0.0
                && q[1] >= 0.0
                && q[0] < f64::from(quilt.width)
                && q[1] < f64::from(quilt.height);
            if !in_image || inside(infant, q) {
                continue;
            }
            seen += 1;
            quilt_hits += usize::from(inside(quilt, q));
        }
    }
    if seen == 0 {
        1.0
    } else {
        quilt_hits as f64 / seen as f64
    }
}

/// Whether some point has quilt on two opposite sides of it: samples at `radius` in opposite directions,
/// both off the infant and both quilt.
pub fn quilt_on_both_sides(points: &[Point], infant: &Mask, quilt: &Mask, radius: f64) -> bool {
    let quilt_at = |q: Point| {
        q[0] >= 0.0
            && q[1] >= 0.0
            && q[0] < f64::from(quilt.width)
            && q[1] < f64::from(quilt.height)
            && !inside(infant, q)
            && inside(quilt, q)
    };
    points.iter().any(|p| {
        (0..12).any(|k| {
            let a = std::f64::consts::PI * k as f64 / 12.0;
            let (dx, dy) = (radius * a.cos(), radius * a.sin());
            quilt_at([p[0] + dx, p[1] + dy]) && quilt_at([p[0] - dx, p[1] - dy])
        })
    })
}

/// The limb's point farthest toward the feet: among its keypoints and the pixels of its mask within
/// `reach` of them (a mask that leaked onto the body does not count).
pub fn lowest_point(points: &[Point], mask: &Mask, feet: Point, reach: f64) -> Point {
    let along = |p: &Point| p[0] * feet[0] + p[1] * feet[1];
    let mut best = points
        .iter()
        .copied()
        .max_by(|a, b| along(a).total_cmp(&along(b)))
        .unwrap_or([0.0, 0.0]);
    let w = mask.width as usize;
    for (i, _) in mask.data.iter().enumerate().filter(|(_, &v)| v != 0) {
        let q = [(i % w) as f64 + 0.5, (i / w) as f64 + 0.5];
        let near = points
            .iter()
            .any(|p| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= reach * reach);
        if near && along(&q) > along(&best) {
            best = q;
        }
    }
    best
}
