//! A sleeping infant lies on its back (safe sleep: "back to sleep"), so seen from an overhead camera the
//! front of the torso faces the lens. A pose model that reads the torso the other way round has mistaken
//! left for right (BlazePose does on a few frames: with the body's points in the right places, it labels
//! them as seen from behind). This module tells that from the torso's handedness and puts the labels back.

use tuck_api::Keypoints;

const LEFT_SHOULDER: usize = 5;
const RIGHT_SHOULDER: usize = 6;
const LEFT_HIP: usize = 11;
const RIGHT_HIP: usize = 12;

/// Below this width across the axis (shoulders' and hips' spans summed, as a fraction of the torso's
/// length; about 0.9 for an infant seen square on) the torso is seen too edge-on to tell front from back.
const MIN_WIDTH: f32 = 0.1;

/// Whether the torso's four points say the back faces the camera: `Some(true)` when they do, `Some(false)`
/// when the front does, `None` when a point is missing or the torso is seen edge-on.
///
/// In image pixels (x right, y down) a person facing the camera with the head up has their left shoulder
/// and hip on the image's right: the cross product of the axis (hips → shoulders) with the left-right
/// direction (right → left) is positive. It is negative for a person seen from behind.
pub fn back_to_camera(k: &Keypoints) -> Option<bool> {
    let p = |i: usize| {
        k.points
            .get(i)
            .filter(|p| p.score > 0.0)
            .map(|p| (p.x, p.y))
    };
    let (ls, rs, lh, rh) = (
        p(LEFT_SHOULDER)?,
        p(RIGHT_SHOULDER)?,
        p(LEFT_HIP)?,
        p(RIGHT_HIP)?,
    );
    let axis = (
        (ls.0 + rs.0 - lh.0 - rh.0) / 2.0,
        (ls.1 + rs.1 - lh.1 - rh.1) / 2.0,
    );
    let side = (ls.0 - rs.0 + lh.0 - rh.0, ls.1 - rs.1 + lh.1 - rh.1);
    let cross = axis.0 * side.1 - axis.1 * side.0;
    // cross / |axis| is the width across the axis.
    let length2 = axis.0 * axis.0 + axis.1 * axis.1;
    if length2.is_nan() || length2 <= 0.0 || cross.abs() < MIN_WIDTH * length2 {
        return None;
    }
    Some(cross < 0.0)
}

/// `k` as seen from the front: left and right exchanged when the torso says the back faces the camera,
/// unchanged otherwise. Returns whether it exchanged them.
pub fn face_up(k: Keypoints) -> (Keypoints, bool) {
    if back_to_camera(&k) == Some(true) {
        (crate::sim::swap_left_right(&k), true)
    } else {
        (k, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_api::Keypoint;

    /// A person facing the camera, head up: left shoulder and hip on the image's right.
    fn facing() -> Keypoints {
        let mut k = Keypoints::unseen();
        let mut put = |i: usize, x: f32, y: f32| {
            k.points[i] = Keypoint { x, y, score: 0.9 };
        };
        put(0, 100.0, 40.0); // nose
        put(LEFT_SHOULDER, 120.0, 80.0);
        put(RIGHT_SHOULDER, 80.0, 80.0);
        put(LEFT_HIP, 115.0, 160.0);
        put(RIGHT_HIP, 85.0, 160.0);
        put(9, 140.0, 150.0); // left wrist
        put(10, 60.0, 150.0); // right wrist
        k
    }

    fn rotated(k: &Keypoints, angle: f32) -> Keypoints {
        let (s, c) = angle.sin_cos();
        let mut out = k.clone();
        for p in out.points.iter_mut().filter(|p| p.score > 0.0) {
            let (x, y) = (p.x - 100.0, p.y - 100.0);
            (p.x, p.y) = (100.0 + c * x - s * y, 100.0 + s * x + c * y);
        }
        out
    }

    #[test]
    fn a_front_is_a_front_at_any_angle_and_a_mirrored_one_is_put_back() {
        for step in 0..12 {
            let angle = step as f32 * std::f32::consts::TAU / 12.0;
            let front = rotated(&facing(), angle);
            assert_eq!(back_to_camera(&front), Some(false), "angle {angle}");
            let (same, exchanged) = face_up(front.clone());
            assert!(!exchanged);
            assert_eq!(same.points, front.points);

            let mislabelled = crate::sim::swap_left_right(&front);
            assert_eq!(back_to_camera(&mislabelled), Some(true), "angle {angle}");
            let (fixed, exchanged) = face_up(mislabelled);
            assert!(exchanged);
            assert_eq!(fixed.points, front.points);
        }
    }

    #[test]
    fn a_missing_hip_or_an_edge_on_torso_leaves_the_labels_alone() {
        let mut k = crate::sim::swap_left_right(&facing());
        k.points[LEFT_HIP].score = 0.0;
        assert_eq!(back_to_camera(&k), None);
        assert!(!face_up(k).1);

        let mut edge_on = facing();
        for i in [LEFT_SHOULDER, LEFT_HIP] {
            edge_on.points[i].x = 100.0;
        }
        for i in [RIGHT_SHOULDER, RIGHT_HIP] {
            edge_on.points[i].x = 100.5;
        }
        assert_eq!(back_to_camera(&edge_on), None);
    }
}
