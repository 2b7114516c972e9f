//! `segment.sim`: the simulator's instance masks answering a prompt the way a promptable model would.
//!
//! A prompt selects one instance: the coarsest one (quilt or whole infant) that holds the most positive
//! points and no negative point; when every coarse instance holding positives also holds a negative, the
//! finest level (one limb) is asked the same question. So head points give the infant, points on the quilt
//! with negatives on the infant give the quilt, and points on an arm with negatives on the quilt and the
//! body give that arm — the three prompts the paper's recognition makes.

use crate::{Prompt, SegmentError};
use std::collections::BTreeMap;
use tuck_api::{Mask, Value};

/// Instance masks by level, coarse first, as the simulator's ground truth names them.
const LEVELS: [&[&str]; 2] = [
    &["mask/quilt", "mask/infant"],
    &[
        "mask/left_arm",
        "mask/right_arm",
        "mask/left_leg",
        "mask/right_leg",
    ],
];

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TruthError {
    #[error(
        "segment.sim needs the simulator's ground truth: connect `truth` to Observe's `truth` on the sim backend"
    )]
    NoTruth,
    #[error("ground truth `{key}` is {found}×{found_h}, the image is {width}×{height}")]
    SizeMismatch {
        key: String,
        found: u32,
        found_h: u32,
        width: u32,
        height: u32,
    },
}

fn hits(mask: &Mask, points: &[[f32; 2]]) -> usize {
    points
        .iter()
        .filter(|p| {
            let (x, y) = (p[0].floor(), p[1].floor());
            x >= 0.0
                && y >= 0.0
                && (x as u32) < mask.width
                && (y as u32) < mask.height
                && mask.data[y as usize * mask.width as usize + x as usize] != 0
        })
        .count()
}

/// The instance a prompt selects, or an empty mask when no instance holds a positive point without a
/// negative one (a prompt on the bare mattress).
pub fn segment_truth(
    truth: &BTreeMap<String, Value>,
    width: u32,
    height: u32,
    prompt: &Prompt,
) -> Result<Mask, SegmentError> {
    let inside = |p: &&[f32; 2]| {
        p[0].is_finite()
            && p[1].is_finite()
            && p[0] >= 0.0
            && p[1] >= 0.0
            && p[0] < width as f32
            && p[1] < height as f32
    };
    let positive: Vec<[f32; 2]> = prompt.positive.iter().filter(inside).copied().collect();
    let negative: Vec<[f32; 2]> = prompt.negative.iter().filter(inside).copied().collect();
    if positive.is_empty() {
        return Err(SegmentError::NoPositivePoint { width, height });
    }
    for level in LEVELS {
        let mut best: Option<(usize, &Mask)> = None;
        for key in level {
            let Some(Value::Mask(mask)) = truth.get(*key) else {
                return Err(TruthError::NoTruth.into());
            };
            if mask.width != width || mask.height != height {
                return Err(TruthError::SizeMismatch {
                    key: (*key).into(),
                    found: mask.width,
                    found_h: mask.height,
                    width,
                    height,
                }
                .into());
            }
            let n = hits(mask, &positive);
            if n > 0 && hits(mask, &negative) == 0 && best.is_none_or(|(b, _)| n > b) {
                best = Some((n, mask));
            }
        }
        if let Some((_, mask)) = best {
            return Ok(mask.clone());
        }
    }
    Ok(Mask {
        width,
        height,
        data: vec![0; width as usize * height as usize],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(x0: usize, x1: usize) -> Value {
        let mut data = vec![0; 10 * 4];
        for y in 0..4 {
            for x in x0..x1 {
                data[y * 10 + x] = 1;
            }
        }
        Value::Mask(Mask {
            width: 10,
            height: 4,
            data,
        })
    }

    fn truth() -> BTreeMap<String, Value> {
        let mut t = BTreeMap::new();
        t.insert("mask/quilt".into(), block(0, 4));
        t.insert("mask/infant".into(), block(4, 10));
        t.insert("mask/left_arm".into(), block(8, 10));
        t.insert("mask/right_arm".into(), block(0, 0));
        t.insert("mask/left_leg".into(), block(0, 0));
        t.insert("mask/right_leg".into(), block(0, 0));
        t
    }

    fn prompt(pos: &[[f32; 2]], neg: &[[f32; 2]]) -> Prompt {
        Prompt {
            positive: pos.to_vec(),
            negative: neg.to_vec(),
        }
    }

    #[test]
    fn the_prompt_picks_the_coarsest_instance_without_negatives() {
        let t = truth();
        let infant = segment_truth(&t, 10, 4, &prompt(&[[5.5, 1.5], [9.5, 1.5]], &[])).unwrap();
        assert_eq!(Some(&Value::Mask(infant)), t.get("mask/infant"));
        // A stray positive on the quilt loses to the two on the infant.
        let infant = segment_truth(
            &t,
            10,
            4,
            &prompt(&[[1.5, 1.5], [5.5, 1.5], [6.5, 1.5]], &[]),
        );
        assert_eq!(Some(&Value::Mask(infant.unwrap())), t.get("mask/infant"));
        let arm = segment_truth(&t, 10, 4, &prompt(&[[9.5, 1.5]], &[[5.5, 1.5]])).unwrap();
        assert_eq!(Some(&Value::Mask(arm)), t.get("mask/left_arm"));
    }

    #[test]
    fn a_prompt_on_nothing_gives_an_empty_mask_and_no_positive_is_an_error() {
        let mut t = truth();
        t.insert("mask/quilt".into(), block(0, 0));
        let m = segment_truth(&t, 10, 4, &prompt(&[[1.5, 1.5]], &[])).unwrap();
        assert!(m.data.iter().all(|&v| v == 0));
        assert!(matches!(
            segment_truth(&t, 10, 4, &prompt(&[[-1.0, 1.5], [f32::NAN, 0.0]], &[])),
            Err(SegmentError::NoPositivePoint { .. })
        ));
        assert!(matches!(
            segment_truth(&BTreeMap::new(), 10, 4, &prompt(&[[1.5, 1.5]], &[])),
            Err(SegmentError::Truth(TruthError::NoTruth))
        ));
    }
}
