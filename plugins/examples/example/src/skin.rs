//! `example.skin`: a third party's pose model, to show one can be added without touching tuck. It is no
//! detector: it puts the nose (COCO-WholeBody keypoint 0) at the centroid of the skin-coloured pixels and
//! leaves the other 132 keypoints missing. Nothing downstream should be run on it but a demonstration.

use tuck_api::{Frame, Keypoint, Keypoints, ModelError, Params, PoseModel, Value};

pub struct Skin {
    /// Fewer skin pixels than this is nobody in view.
    min_pixels: usize,
}

impl Skin {
    /// Reads its one setting, `min_pixels` (default 50), from DetectPose's `model_options`; any other key
    /// is an error when the tree is built.
    pub fn from_params(p: &Params) -> Result<Skin, ModelError> {
        let mut skin = Skin { min_pixels: 50 };
        let Some(Value::Map(options)) = p.values.get("model_options") else {
            return Ok(skin);
        };
        for (key, value) in options {
            match (key.as_str(), value) {
                ("min_pixels", Value::Int(n)) if *n >= 1 => skin.min_pixels = *n as usize,
                ("min_pixels", other) => {
                    return Err(ModelError::Input(format!(
                        "example.skin: min_pixels must be a whole number from 1, found {other:?}"
                    )))
                }
                (other, _) => {
                    return Err(ModelError::Input(format!(
                        "example.skin: unknown option `{other}`; it takes min_pixels"
                    )))
                }
            }
        }
        Ok(skin)
    }
}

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
        if n < self.min_pixels {
            return Ok(None);
        }
        let mut points = Keypoints::unseen().points;
        points[0] = Keypoint {
            x: (sx / n as f64) as f32,
            y: (sy / n as f64) as f32,
            score: 0.5,
        };
        Ok(Some(Keypoints { points }))
    }
}
