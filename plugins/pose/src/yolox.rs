//! Decoding the raw YOLOX head output (`output`, 1×8400×85 for a 640 input) into person boxes.
//!
//! The exported model stops before YOLOX's own decoding: per anchor it gives raw
//! `[x, y, w, h]`, a sigmoid objectness and 80 sigmoid class scores. Anchors are the cells of
//! three grids (strides 8, 16, 32), concatenated finest first, each row-major (x fastest):
//! `xy = (raw_xy + cell) * stride`, `wh = exp(raw_wh) * stride`.

use tuck_onnx::ndarray::ArrayView2;

use crate::letterbox::Letterbox;
use crate::nms::PersonBox;

/// Strides of the three YOLOX output grids, in output order.
pub const STRIDES: [usize; 3] = [8, 16, 32];
/// Values per anchor: box (4), objectness (1), class scores (80).
pub const VALUES_PER_ANCHOR: usize = 85;
/// COCO class 0.
pub const PERSON_CLASS: usize = 0;
/// Column of the objectness in an anchor's row.
const OBJECTNESS: usize = 4;
/// Column of the first class score.
const FIRST_CLASS: usize = 5;

/// Number of anchors for a square input of side `input_size`: 8400 for 640.
pub const fn anchor_count(input_size: usize) -> usize {
    let mut n = 0;
    let mut i = 0;
    while i < STRIDES.len() {
        let cells = input_size / STRIDES[i];
        n += cells * cells;
        i += 1;
    }
    n
}

/// One anchor: its grid cell and the stride of its grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Anchor {
    pub cell_x: usize,
    pub cell_y: usize,
    pub stride: usize,
}

/// Every anchor of a square `input_size` input, in the order of the output's rows.
pub fn anchors(input_size: usize) -> impl Iterator<Item = Anchor> {
    STRIDES.into_iter().flat_map(move |stride| {
        let cells = input_size / stride;
        (0..cells * cells).map(move |i| Anchor {
            cell_x: i % cells,
            cell_y: i / cells,
            stride,
        })
    })
}

/// Decodes one anchor's row to a box in detector-input pixels, with `score` attached.
pub fn decode_box(raw: [f32; 4], anchor: Anchor, score: f32) -> PersonBox {
    let stride = anchor.stride as f32;
    let cx = (raw[0] + anchor.cell_x as f32) * stride;
    let cy = (raw[1] + anchor.cell_y as f32) * stride;
    let w = raw[2].exp() * stride;
    let h = raw[3].exp() * stride;
    PersonBox {
        x0: cx - w / 2.0,
        y0: cy - h / 2.0,
        x1: cx + w / 2.0,
        y1: cy + h / 2.0,
        score,
    }
}

/// The person boxes in `output` (anchors × 85, rows in [`anchors`] order) scoring above
/// `score_threshold`, in original-image pixels (the letterbox undone), unsorted and before NMS.
///
/// Score is objectness × person score. Boxes that decode to non-finite or empty extents (an
/// overflowing `exp`, NaN from a broken model) are dropped rather than passed on. Returns
/// nothing when `output` is not anchors × 85 for `input_size`.
pub fn person_boxes(
    output: ArrayView2<'_, f32>,
    input_size: usize,
    letterbox: &Letterbox,
    score_threshold: f32,
) -> Vec<PersonBox> {
    if output.dim() != (anchor_count(input_size), VALUES_PER_ANCHOR) {
        return Vec::new();
    }
    let mut boxes = Vec::new();
    for (row, anchor) in output.rows().into_iter().zip(anchors(input_size)) {
        let score = row[OBJECTNESS] * row[FIRST_CLASS + PERSON_CLASS];
        // Kept only when strictly above, as YOLOX's `cls_scores > score_thr`; NaN never is.
        if score.is_nan() || score <= score_threshold {
            continue;
        }
        let b = decode_box([row[0], row[1], row[2], row[3]], anchor, score);
        let b = PersonBox {
            x0: letterbox.to_image(b.x0),
            y0: letterbox.to_image(b.y0),
            x1: letterbox.to_image(b.x1),
            y1: letterbox.to_image(b.y1),
            score,
        };
        let finite = [b.x0, b.y0, b.x1, b.y1].iter().all(|v| v.is_finite());
        if finite && b.x1 > b.x0 && b.y1 > b.y0 {
            boxes.push(b);
        }
    }
    boxes
}

#[cfg(test)]
mod tests {
    use super::*;
    use tuck_onnx::ndarray::Array2;

    const SQUARE: Letterbox = Letterbox {
        ratio: 1.0,
        resized_width: 640,
        resized_height: 640,
    };

    #[test]
    fn anchors_are_finest_grid_first_row_major() {
        assert_eq!(anchor_count(640), 8400);
        let all: Vec<Anchor> = anchors(640).collect();
        assert_eq!(all.len(), 8400);
        let a = |cell_x, cell_y, stride| Anchor {
            cell_x,
            cell_y,
            stride,
        };
        assert_eq!(all[0], a(0, 0, 8));
        assert_eq!(all[1], a(1, 0, 8));
        assert_eq!(all[80], a(0, 1, 8));
        assert_eq!(all[6399], a(79, 79, 8));
        assert_eq!(all[6400], a(0, 0, 16));
        assert_eq!(all[6400 + 41], a(1, 1, 16));
        assert_eq!(all[8000], a(0, 0, 32));
        assert_eq!(all[8399], a(19, 19, 32));
    }

    #[test]
    fn box_decoding_adds_the_cell_and_exponentiates_the_size() {
        let anchor = Anchor {
            cell_x: 3,
            cell_y: 5,
            stride: 16,
        };
        let b = decode_box([0.5, 0.25, 2.0_f32.ln(), 0.0], anchor, 0.7);
        // Centre (56, 84), size 32 × 16.
        assert_eq!(
            (b.x0, b.y0, b.x1, b.y1, b.score),
            (40.0, 76.0, 72.0, 92.0, 0.7)
        );
    }

    fn output_with(rows: &[(usize, [f32; 4], f32, usize, f32)]) -> Array2<f32> {
        let mut out = Array2::zeros((8400, 85));
        for &(index, raw, objectness, class, class_score) in rows {
            for (i, v) in raw.iter().enumerate() {
                out[[index, i]] = *v;
            }
            out[[index, 4]] = objectness;
            out[[index, 5 + class]] = class_score;
        }
        out
    }

    #[test]
    fn keeps_people_above_the_threshold_and_undoes_the_letterbox() {
        let out = output_with(&[
            (6400 + 41, [0.5, 0.5, 0.0, 0.0], 0.9, 0, 0.5), // person, 0.45
            (10, [0.0, 0.0, 0.0, 0.0], 0.9, 2, 0.99),       // a car
            (20, [0.0, 0.0, 0.0, 0.0], 0.5, 0, 0.6),        // person at exactly 0.3
        ]);
        let half = Letterbox {
            ratio: 0.5,
            resized_width: 640,
            resized_height: 320,
        };
        let boxes = person_boxes(out.view(), 640, &half, 0.3);
        assert_eq!(boxes.len(), 1, "{boxes:?}");
        let b = boxes[0];
        // Centre (24, 24), 16 wide in the input; doubled in the image.
        assert_eq!((b.x0, b.y0, b.x1, b.y1), (32.0, 32.0, 64.0, 64.0));
        assert!((b.score - 0.45).abs() < 1e-6);
    }

    #[test]
    fn non_finite_boxes_and_wrong_shapes_give_nothing() {
        let out = output_with(&[
            (0, [0.0, 0.0, 100.0, 0.0], 1.0, 0, 1.0),    // exp overflows
            (1, [f32::NAN, 0.0, 0.0, 0.0], 1.0, 0, 1.0), // NaN centre
            (2, [0.0, 0.0, 0.0, 0.0], f32::NAN, 0, 1.0), // NaN score
            (3, [0.0, 0.0, -200.0, 0.0], 1.0, 0, 1.0),   // zero width
        ]);
        assert!(person_boxes(out.view(), 640, &SQUARE, 0.3).is_empty());
        let wrong = Array2::<f32>::ones((100, 85));
        assert!(person_boxes(wrong.view(), 640, &SQUARE, 0.3).is_empty());
    }
}
