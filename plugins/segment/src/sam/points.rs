//! A [`Prompt`] as the SAM decoder's `point_coords` / `point_labels`.
//!
//! What `SamPredictor.predict` (and segment-anything's ONNX example) does with clicks:
//!
//! * Coordinates go into the resized-1024 frame with `ResizeLongestSide.apply_coords`: x times
//!   new width / old width, y times new height / old height (per axis, with the rounded resized sizes,
//!   so not exactly 1024 / long side on the short axis).
//! * Labels are 1 for a positive point, 0 for a negative one.
//! * Without a box, one padding point (0, 0) labelled −1 is appended (the exported decoder has no
//!   optional inputs; −1 selects SAM's "not a point" embedding).
//!
//! SAM's coordinates are pixel indices: the decoder adds 0.5 itself before encoding positions, so pixel
//! i's centre is i. [`Prompt`]'s are continuous, pixel i's centre at i + 0.5, so 0.5 comes off first; a
//! point at a pixel's centre reaches SAM exactly as a click on that pixel would.
//!
//! Points outside the image or not finite are dropped, as [`crate::segment`] drops them.

use crate::Prompt;

use super::input::IMAGE_SIZE;
use super::resize::preprocess_size;

/// Label of a point on the object.
pub const POSITIVE: f32 = 1.0;
/// Label of a point off the object.
pub const NEGATIVE: f32 = 0.0;
/// Label of the padding point that stands in for the missing box.
pub const PADDING: f32 = -1.0;

/// Decoder point inputs: positives first, then negatives, then the padding point.
#[derive(Clone, Debug, PartialEq)]
pub struct DecoderPoints {
    /// (x, y) in the resized-1024 frame, SAM's pixel-index convention.
    pub coords: Vec<[f32; 2]>,
    pub labels: Vec<f32>,
}

impl DecoderPoints {
    /// The number of points the decoder sees, padding included (`point_coords.shape[1]`).
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
}

/// The decoder points for `prompt` on a `width` × `height` image; `None` when no positive point lies
/// inside the image (or the image cannot be resized, see [`preprocess_size`]).
pub fn decoder_points(prompt: &Prompt, width: u32, height: u32) -> Option<DecoderPoints> {
    let (new_width, new_height) = preprocess_size(width, height, IMAGE_SIZE)?;
    let scale_x = new_width as f64 / f64::from(width);
    let scale_y = new_height as f64 / f64::from(height);
    let inside = |[x, y]: &[f32; 2]| {
        x.is_finite()
            && y.is_finite()
            && *x >= 0.0
            && *y >= 0.0
            && *x < width as f32
            && *y < height as f32
    };
    // f64 as apply_coords computes it (coords.astype(float)), f32 as the decoder takes it.
    let to_sam = |[x, y]: &[f32; 2]| {
        [
            ((f64::from(*x) - 0.5) * scale_x) as f32,
            ((f64::from(*y) - 0.5) * scale_y) as f32,
        ]
    };
    let mut points = DecoderPoints {
        coords: Vec::new(),
        labels: Vec::new(),
    };
    for (list, label) in [(&prompt.positive, POSITIVE), (&prompt.negative, NEGATIVE)] {
        for p in list.iter().filter(|p| inside(p)) {
            points.coords.push(to_sam(p));
            points.labels.push(label);
        }
    }
    if !points.labels.contains(&POSITIVE) {
        return None;
    }
    points.coords.push([0.0, 0.0]);
    points.labels.push(PADDING);
    Some(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prompt(positive: &[[f32; 2]], negative: &[[f32; 2]]) -> Prompt {
        Prompt {
            positive: positive.to_vec(),
            negative: negative.to_vec(),
        }
    }

    #[test]
    fn points_are_scaled_into_the_1024_frame_and_padded() {
        // 640×480 → 1024×768: ×1.6 on both axes.
        let p = decoder_points(&prompt(&[[100.5, 60.5]], &[[0.5, 479.5]]), 640, 480).unwrap();
        assert_eq!(p.coords, vec![[160.0, 96.0], [0.0, 766.4], [0.0, 0.0]]);
        assert_eq!(p.labels, vec![1.0, 0.0, -1.0]);
        assert_eq!(p.len(), 3);
    }

    #[test]
    fn each_axis_uses_its_own_rounded_factor() {
        // 640×3 → 1024×5 (3 × 1.6 = 4.8 rounds to 5): y scales by 5/3, not 1.6.
        let p = decoder_points(&prompt(&[[320.5, 2.5]], &[]), 640, 3).unwrap();
        assert_eq!(p.coords[0][0], 512.0);
        assert!((p.coords[0][1] - 2.0 * 5.0 / 3.0).abs() < 1e-6, "{p:?}");
    }

    #[test]
    fn positives_come_first_and_bad_points_are_dropped() {
        let p = decoder_points(
            &prompt(
                &[[f32::NAN, 1.0], [640.0, 1.0], [-0.1, 1.0], [1.5, 2.5]],
                &[[3.5, 4.5], [1.0, f32::INFINITY], [1.0, 480.0]],
            ),
            640,
            480,
        )
        .unwrap();
        assert_eq!(p.labels, vec![1.0, 0.0, -1.0]);
        assert_eq!(p.coords[0], [1.6, 3.2]);
        assert_eq!(p.coords[1], [4.8, 6.4]);
        // The image's edges: 0 is inside, the width is not.
        assert!(decoder_points(&prompt(&[[0.0, 0.0]], &[]), 640, 480).is_some());
        assert!(decoder_points(&prompt(&[[639.99, 479.99]], &[]), 640, 480).is_some());
    }

    #[test]
    fn no_positive_point_inside_is_none() {
        assert_eq!(decoder_points(&prompt(&[], &[[5.0, 5.0]]), 64, 48), None);
        assert_eq!(decoder_points(&prompt(&[[64.0, 5.0]], &[]), 64, 48), None);
        assert_eq!(decoder_points(&prompt(&[[5.0, 5.0]], &[]), 0, 48), None);
    }
}
