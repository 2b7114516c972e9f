//! `example.skin`: a third party's pose model, to show one can be added without touching tuck. It is no
//! detector: it puts the nose (COCO-WholeBody keypoint 0) at the centroid of the skin-coloured pixels and
//! leaves the other 132 keypoints missing. Nothing downstream should be run on it but a demonstration.

use tuck_api::{Frame, Keypoint, Keypoints, ModelError, PoseModel, WHOLEBODY_KEYPOINTS};

pub struct Skin;

/// Fewer skin pixels than this is nobody in view.
const MIN_PIXELS: usize = 50;

/// Kovac et al.'s rule for skin under daylight, on 8-bit RGB.
fn is_skin(r: u8, g: u8, b: u8) -> bool {
    let (r, g, b) = (i32::from(r), i32::from(g), i32::from(b));
    r > 95 && g > 40 && b > 20 && r - g.min(b) > 15 && (r - g).abs() > 15 && r > g && r > b
}

impl PoseModel for Skin {
    fn name(&self) -> &str {
        "example.skin"
    }

    fn detect(&mut self, frame: &Frame) -> Result<Option<Keypoints>, ModelError> {
        let rgb = frame.rgb;
        let (w, h) = (rgb.width as usize, rgb.height as usize);
        if rgb.data.len() != w * h * 3 {
            return Err(ModelError::Input(format!(
                "RGB image is {w}×{h} but holds {} bytes",
                rgb.data.len()
            )));
        }
        let (mut n, mut sx, mut sy) = (0usize, 0f64, 0f64);
        for (i, px) in rgb.data.chunks_exact(3).enumerate() {
            if is_skin(px[0], px[1], px[2]) {
                n += 1;
                sx += (i % w) as f64 + 0.5;
                sy += (i / w) as f64 + 0.5;
            }
        }
        if n < MIN_PIXELS {
            return Ok(None);
        }
        let mut points = vec![
            Keypoint {
                x: 0.0,
                y: 0.0,
                score: 0.0
            };
            WHOLEBODY_KEYPOINTS
        ];
        points[0] = Keypoint {
            x: (sx / n as f64) as f32,
            y: (sy / n as f64) as f32,
            score: 0.5,
        };
        Ok(Some(Keypoints { points }))
    }
}
