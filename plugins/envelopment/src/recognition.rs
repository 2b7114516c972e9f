//! The paper's state recognition on top of any pose and segmentation models: where to prompt for the quilt,
//! which limbs are candidates, and which of them interfere (lie on the quilt).

use crate::hull::{convex_hull, envelopment, mask_hull, Point};
use tuck_api::{Keypoints, Limb, Mask};

/// COCO-WholeBody indices.
pub const NOSE: usize = 0;
pub const FACE: [usize; 5] = [0, 1, 2, 3, 4];
pub const LEFT_SHOULDER: usize = 5;
pub const RIGHT_SHOULDER: usize = 6;

/// The keypoints that stand for each limb in the interference check: elbows and wrists for arms; knees,
/// ankles and feet for legs (the paper's feet count as legs).
pub fn limb_points(limb: Limb) -> &'static [usize] {
    limb.keypoints()
}

pub const LIMBS: [Limb; 4] = [Limb::LeftArm, Limb::RightArm, Limb::LeftLeg, Limb::RightLeg];

pub(crate) fn inside(mask: &Mask, p: Point) -> bool {
    let (x, y) = (p[0].floor(), p[1].floor());
    if x < 0.0 || y < 0.0 || x >= f64::from(mask.width) || y >= f64::from(mask.height) {
        return false;
    }
    mask.data
        .get(y as usize * mask.width as usize + x as usize)
        .is_some_and(|&v| v != 0)
}

/// The nose and the unit image direction from it toward the feet: perpendicular to the shoulder line,
/// on the side of the shoulders' midpoint. When the nose or a shoulder is not seen (an arm or the quilt
/// over a shoulder), the model's low-scored guesses for them are used: the axis only has to point the
/// right way. `None` when the model has no guess at all.
pub fn body_axis(kp: &Keypoints, min_score: f32) -> Option<(Point, Point)> {
    axis_from(kp, min_score).or_else(|| axis_from(kp, f32::MIN_POSITIVE))
}

fn axis_from(kp: &Keypoints, min_score: f32) -> Option<(Point, Point)> {
    let nose = kp.seen(NOSE, min_score)?;
    let (l, r) = (
        kp.seen(LEFT_SHOULDER, min_score)?,
        kp.seen(RIGHT_SHOULDER, min_score)?,
    );
    let shoulder = [r[0] - l[0], r[1] - l[1]];
    let len = (shoulder[0].powi(2) + shoulder[1].powi(2)).sqrt();
    if len < 1e-6 {
        return None;
    }
    let mut dir = [-shoulder[1] / len, shoulder[0] / len];
    let mid = [(l[0] + r[0]) / 2.0, (l[1] + r[1]) / 2.0];
    if dir[0] * (mid[0] - nose[0]) + dir[1] * (mid[1] - nose[1]) < 0.0 {
        dir = [-dir[0], -dir[1]];
    }
    Some((nose, dir))
}

/// The paper's prompt points for the quilt: from the nose toward the feet, along the perpendicular to the
/// shoulder line, every `interval` pixels to the image border, split into those inside the infant mask
/// (P_in: negatives) and outside it (P_out: positives). `None` without a visible nose and shoulders.
pub fn quilt_prompt_points(
    kp: &Keypoints,
    infant: &Mask,
    interval: f64,
    min_score: f32,
) -> Option<(Vec<Point>, Vec<Point>)> {
    let (nose, dir) = body_axis(kp, min_score)?;
    if !interval.is_finite() || interval <= 0.0 {
        return None;
    }
    let (w, h) = (f64::from(infant.width), f64::from(infant.height));
    let (mut p_in, mut p_out) = (Vec::new(), Vec::new());
    for step in 1.. {
        let p = [
            nose[0] + dir[0] * interval * step as f64,
            nose[1] + dir[1] * interval * step as f64,
        ];
        if p[0] < 0.0 || p[1] < 0.0 || p[0] >= w || p[1] >= h || step > 10_000 {
            break;
        }
        if inside(infant, p) {
            p_in.push(p);
        } else {
            p_out.push(p);
        }
    }
    Some((p_in, p_out))
}

/// What the interference check decided for one limb.
#[derive(Clone, Debug, PartialEq)]
pub struct LimbCheck {
    pub limb: Limb,
    /// Visible points of the limb, image pixels.
    pub points: Vec<Point>,
    /// Case 1: every visible point lies inside the quilt mask (the limb is under the quilt, or the pose model
    /// guessed through it).
    pub inside_quilt: bool,
    /// Share of the limb's hull (its points widened by `limb_radius`) inside the quilt mask's hull.
    pub envelopment: f64,
    pub interferes: bool,
}

/// The paper's interference check for every limb with visible points: case 1 excluded, otherwise an
/// interference when the quilt's hull encloses at least `threshold` of the limb's hull.
pub fn check_limbs(
    kp: &Keypoints,
    quilt: &Mask,
    limb_radius: f64,
    threshold: f64,
    min_score: f32,
) -> Vec<LimbCheck> {
    let quilt_hull = mask_hull(quilt);
    let mut out = Vec::new();
    for limb in LIMBS {
        let points: Vec<Point> = limb_points(limb)
            .iter()
            .filter_map(|&k| kp.seen(k, min_score))
            .collect();
        if points.is_empty() {
            continue;
        }
        let inside_quilt = points.iter().all(|&p| inside(quilt, p));
        let hull = convex_hull(&widened(&points, limb_radius));
        let env = envelopment(&hull, &quilt_hull);
        out.push(LimbCheck {
            limb,
            interferes: !inside_quilt && env >= threshold,
            inside_quilt,
            envelopment: env,
            points,
        });
    }
    out
}

/// Each point replaced by an octagon of the given radius, so one or two keypoints still make an area.
pub(crate) fn widened(points: &[Point], radius: f64) -> Vec<Point> {
    let mut out = Vec::with_capacity(points.len() * 8);
    for p in points {
        for k in 0..8 {
            let a = std::f64::consts::TAU * k as f64 / 8.0;
            out.push([p[0] + radius * a.cos(), p[1] + radius * a.sin()]);
        }
    }
    out
}
