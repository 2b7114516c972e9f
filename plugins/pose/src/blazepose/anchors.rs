//! The detector's SSD anchors, made as MediaPipe's `SsdAnchorsCalculator` makes them with the
//! options of `pose_detection_cpu.pbtxt` (mediapipe 0.10.21): 224×224 input, `num_layers: 5`,
//! `strides: [8, 16, 32, 32, 32]`, `anchor_offset: 0.5`, `aspect_ratios: [1.0]`,
//! `fixed_anchor_size: true`.
//!
//! With a fixed anchor size every anchor is 1×1 (the box decoder then scales raw offsets by
//! 1/224 only), so only the centres matter, and `min_scale`/`max_scale` drop out. Consecutive
//! layers of one stride share a feature map; each layer puts two anchors per cell (the aspect
//! ratio 1.0 and the interpolated scale, whose aspect ratio defaults to 1.0), so a cell of the
//! stride-8 map has 2 anchors, of the stride-16 map 2, of the stride-32 map 3 × 2 = 6:
//! 28² × 2 + 14² × 2 + 7² × 6 = 2254.

/// Side of the detector's square input.
pub const DETECTOR_INPUT_SIZE: usize = 224;
/// Strides of the five SSD layers, in output order.
pub const STRIDES: [usize; 5] = [8, 16, 32, 32, 32];
/// Where in its cell an anchor sits, as a fraction of the cell.
pub const ANCHOR_OFFSET: f32 = 0.5;
/// Anchors one layer adds per cell: the aspect ratio 1.0 and the interpolated scale.
const ANCHORS_PER_LAYER_CELL: usize = 2;
/// Rows of the detector's outputs.
pub const ANCHOR_COUNT: usize = anchor_count();

/// An anchor centre in the detector input's normalised coordinates (0..1 across the square).
/// Width and height are 1 for every anchor (`fixed_anchor_size`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    pub x_center: f32,
    pub y_center: f32,
}

const fn anchor_count() -> usize {
    let mut n = 0;
    let mut layer = 0;
    while layer < STRIDES.len() {
        let (last, per_cell) = same_stride_run(layer);
        let cells = feature_map_size(STRIDES[layer]);
        n += cells * cells * per_cell;
        layer = last;
    }
    n
}

/// The end of the run of layers sharing `STRIDES[layer]`, and the anchors per cell they make.
const fn same_stride_run(layer: usize) -> (usize, usize) {
    let mut last = layer;
    while last < STRIDES.len() && STRIDES[last] == STRIDES[layer] {
        last += 1;
    }
    (last, (last - layer) * ANCHORS_PER_LAYER_CELL)
}

/// `ceil(224 / stride)`, as the calculator sizes feature maps.
const fn feature_map_size(stride: usize) -> usize {
    DETECTOR_INPUT_SIZE.div_ceil(stride)
}

/// Every anchor in the order of the detector's output rows: feature maps finest first, each
/// row-major (x fastest), the anchors of one cell together.
pub fn anchors() -> Vec<Anchor> {
    let mut out = Vec::with_capacity(ANCHOR_COUNT);
    let mut layer = 0;
    while layer < STRIDES.len() {
        let (last, per_cell) = same_stride_run(layer);
        let cells = feature_map_size(STRIDES[layer]);
        for y in 0..cells {
            for x in 0..cells {
                // f32 as in the calculator: (x + offset) * 1.0f / feature_map_width.
                let anchor = Anchor {
                    x_center: (x as f32 + ANCHOR_OFFSET) / cells as f32,
                    y_center: (y as f32 + ANCHOR_OFFSET) / cells as f32,
                };
                out.extend(std::iter::repeat_n(anchor, per_cell));
            }
        }
        layer = last;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn anchor(x_center: f32, y_center: f32) -> Anchor {
        Anchor { x_center, y_center }
    }

    #[test]
    fn there_are_2254_anchors_in_three_feature_maps() {
        let all = anchors();
        assert_eq!(ANCHOR_COUNT, 2254);
        assert_eq!(all.len(), 2254);
        // 28×28 cells of 2, then 14×14 of 2, then 7×7 of 6.
        assert_eq!(feature_map_size(8), 28);
        assert_eq!(feature_map_size(16), 14);
        assert_eq!(feature_map_size(32), 7);
        assert_eq!(same_stride_run(0), (1, 2));
        assert_eq!(same_stride_run(1), (2, 2));
        assert_eq!(same_stride_run(2), (5, 6));
    }

    #[test]
    fn first_and_last_anchors_and_the_map_boundaries() {
        let all = anchors();
        let first = anchor(0.5 / 28.0, 0.5 / 28.0);
        assert_eq!(all[0], first);
        assert_eq!(all[1], first, "two anchors per stride-8 cell");
        assert_eq!(all[2], anchor(1.5 / 28.0, 0.5 / 28.0));
        assert_eq!(all[2 * 28], anchor(0.5 / 28.0, 1.5 / 28.0));
        assert_eq!(all[1567], anchor(27.5 / 28.0, 27.5 / 28.0));
        assert_eq!(all[1568], anchor(0.5 / 14.0, 0.5 / 14.0));
        assert_eq!(all[1959], anchor(13.5 / 14.0, 13.5 / 14.0));
        for (i, a) in all.iter().enumerate().take(1966).skip(1960) {
            assert_eq!(*a, anchor(0.5 / 7.0, 0.5 / 7.0), "anchor {i}");
        }
        assert_eq!(all[1966], anchor(1.5 / 7.0, 0.5 / 7.0));
        let last = anchor(6.5 / 7.0, 6.5 / 7.0);
        assert_eq!(all[2253], last);
        assert!((last.x_center - 0.928_571_4).abs() < 1e-6);
        assert!((first.x_center - 0.017_857_14).abs() < 1e-7);
    }
}
