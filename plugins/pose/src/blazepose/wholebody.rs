//! BlazePose's 33 landmarks on the COCO-WholeBody keypoints tuck works in.
//!
//! BlazePose numbers its landmarks 0 nose; 1–3 left eye inner, centre, outer; 4–6 the right
//! eye; 7, 8 ears; 9, 10 mouth corners; 11–16 shoulders, elbows, wrists (left, right); 17–22
//! pinky, index and thumb points of each hand; 23–28 hips, knees, ankles; 29, 30 heels; 31,
//! 32 the foot index (toe tip). "Left" is the person's left, as in COCO.
//!
//! What maps:
//! * the 17 COCO body keypoints, one to one (eyes from the eye centres, 2 and 5);
//! * heels onto the WholeBody heels (19, 22), foot index onto the big toes (17, 20): BlazePose's
//!   foot index is the tip of the foot, where the big toe is; there is no small toe (18, 21);
//! * each wrist also onto its hand's root keypoint (91, 112), which COCO-WholeBody defines as
//!   the same wrist.
//!
//! What does not: BlazePose's pinky, index and thumb points are single "knuckle" points of
//! each finger whose exact joint (MCP or PIP; for the thumb which of its joints) MediaPipe's
//! public description leaves open, so they are not forced onto one of the 21 hand keypoints;
//! the eye corners and mouth corners are not put on the 68 face keypoints either. Every
//! keypoint not listed has score 0.

use tuck_api::{Keypoint, Keypoints};

use super::landmarks::{Landmark, POSE_LANDMARKS};

/// (BlazePose landmark, COCO-WholeBody keypoint) pairs.
pub const BLAZEPOSE_TO_WHOLEBODY: [(usize, usize); 23] = [
    (0, 0),    // nose
    (2, 1),    // left eye
    (5, 2),    // right eye
    (7, 3),    // left ear
    (8, 4),    // right ear
    (11, 5),   // left shoulder
    (12, 6),   // right shoulder
    (13, 7),   // left elbow
    (14, 8),   // right elbow
    (15, 9),   // left wrist
    (16, 10),  // right wrist
    (23, 11),  // left hip
    (24, 12),  // right hip
    (25, 13),  // left knee
    (26, 14),  // right knee
    (27, 15),  // left ankle
    (28, 16),  // right ankle
    (31, 17),  // left foot index → left big toe
    (29, 19),  // left heel
    (32, 20),  // right foot index → right big toe
    (30, 22),  // right heel
    (15, 91),  // left wrist, again, as the left hand's root
    (16, 112), // right wrist, again, as the right hand's root
];

/// The 133 COCO-WholeBody keypoints from BlazePose's landmarks in image pixels: position from
/// the landmark, score its visibility (clamped to 0..1, NaN → 0); every other keypoint at the
/// origin with score 0. Fewer than 33 landmarks leave the missing ones at score 0.
pub fn to_wholebody(landmarks: &[Landmark]) -> Keypoints {
    let mut points = Keypoints::unseen().points;
    for &(from, to) in &BLAZEPOSE_TO_WHOLEBODY {
        let (Some(lm), Some(point)) = (
            landmarks[..landmarks.len().min(POSE_LANDMARKS)].get(from),
            points.get_mut(to),
        ) else {
            continue;
        };
        let score = if lm.visibility.is_nan() {
            0.0
        } else {
            lm.visibility.clamp(0.0, 1.0)
        };
        *point = Keypoint {
            x: lm.x,
            y: lm.y,
            score,
        };
    }
    Keypoints { points }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn landmarks() -> Vec<Landmark> {
        (0..33)
            .map(|i| Landmark {
                x: 10.0 * i as f32,
                y: 1000.0 + i as f32,
                z: 0.0,
                visibility: 0.5 + i as f32 / 100.0,
                presence: 1.0,
            })
            .collect()
    }

    #[test]
    fn body_feet_and_wrists_map_and_nothing_else_scores() {
        let lms = landmarks();
        let kp = to_wholebody(&lms);
        assert_eq!(kp.points.len(), 133);
        let want: &[(usize, usize)] = &[
            (0, 0),
            (1, 2),
            (2, 5),
            (3, 7),
            (4, 8),
            (5, 11),
            (6, 12),
            (7, 13),
            (8, 14),
            (9, 15),
            (10, 16),
            (11, 23),
            (12, 24),
            (13, 25),
            (14, 26),
            (15, 27),
            (16, 28),
            (17, 31),
            (19, 29),
            (20, 32),
            (22, 30),
            (91, 15),
            (112, 16),
        ];
        for &(wholebody, blazepose) in want {
            let p = kp.points[wholebody];
            let lm = lms[blazepose];
            assert_eq!(
                (p.x, p.y, p.score),
                (lm.x, lm.y, lm.visibility),
                "keypoint {wholebody}"
            );
        }
        let mapped: Vec<usize> = want.iter().map(|w| w.0).collect();
        for (k, p) in kp.points.iter().enumerate() {
            if !mapped.contains(&k) {
                assert_eq!(p.score, 0.0, "keypoint {k} should be missing");
            }
        }
    }

    #[test]
    fn scores_are_clamped_and_short_input_is_missing() {
        let mut lms = landmarks();
        lms[0].visibility = f32::NAN;
        lms[11].visibility = 1.5;
        let kp = to_wholebody(&lms);
        assert_eq!(kp.points[0].score, 0.0);
        assert_eq!(kp.points[5].score, 1.0);
        let kp = to_wholebody(&lms[..12]);
        assert_eq!(kp.points[5].x, lms[11].x);
        assert_eq!(kp.points[6].score, 0.0, "landmark 12 absent");
        assert_eq!(kp.points[9].score, 0.0, "landmark 15 absent");
    }
}
