//! tuck-segment: a classical prompted segmenter, no learned weights.
//!
//! [`segment`] takes an RGB image, optionally a depth image, and prompt points (positive: on the object,
//! negative: not on it) and returns the object's mask. It is GrabCut-like: colour Gaussian mixtures for the
//! object and its surroundings, a contrast- and depth-sensitive smoothness term, and a minimum graph cut
//! (Boykov–Kolmogorov), iterated. Depth, when present, adds two cues: the support plane (the mattress) is
//! never the object, and the object is the region standing out of the support that the positive points lie
//! on. See [`segment`] for the steps.
//!
//! The paper's two uses: the infant from points on its head (nose, eyes, ears) — the whole infant comes
//! back, because the region the head belongs to is grown over the whole raised body and only then cut down
//! by colour; and the quilt from points on it, with negative points on the infant.

mod claim;
mod gmm;
mod grid;
mod maxflow;
mod node;
mod parts;
mod pipeline;
mod plane;
mod raster;
pub mod sam;
pub mod segmenter;
pub mod truth;

pub use node::Segment;
pub use plane::SupportPlane;
pub use segmenter::{Frame, Segmenter};

/// Registers the `Segment` node and the segmenters `segment.classical`, `segment.sim` (reads the
/// simulator's ground truth) and `segment.sam`.
pub fn register(r: &mut tuck_api::Registrar) -> Result<(), tuck_api::RegisterError> {
    r.node::<Segment>()?;
    r.segmenter(
        segmenter::CLASSICAL,
        "the classical graph cut: colour and depth, no weights (min_height_m)",
        Segmenter::classical,
    )?;
    r.segmenter(
        segmenter::SIM,
        "the simulator's instance buffer (ground truth); simulator only",
        |_: &tuck_api::Params| Ok(Segmenter::Sim),
    )?
    .reads_ground_truth();
    r.segmenter(
        segmenter::SAM,
        "Segment Anything from the user's ONNX exports (sam_encoder, sam_decoder)",
        Segmenter::sam,
    )?;
    Ok(())
}
use tuck_api::{DepthImage, Mask, RgbImage};

/// Prompt points in image pixels: the perception API's, shared with every registered segmenter.
pub use tuck_api::Prompt;

/// Tuning of [`segment`]. The defaults suit a 640×480 RGB-D camera about a metre above a bed.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentParams {
    /// The iterative stage runs on the image box-downsampled by the smallest integer factor that leaves at
    /// most this many pixels; the boundary is then refined at full resolution. Default 20 000 (a factor 4
    /// for 640×480), which keeps an unoptimised build well under a second per frame.
    pub work_pixels: usize,
    /// GrabCut rounds (refit the colour models, cut again). Default 4.
    pub iterations: usize,
    /// Gaussian components per colour model (a patchwork quilt needs many). Default 10.
    pub components: usize,
    /// Weight of the smoothness term against the colour term (GrabCut's γ, here on a 4-connected grid).
    /// Default 20.
    pub smoothness: f32,
    /// Depth difference between neighbours, metres, at which the smoothness term has fallen to
    /// e^-½ (a depth edge is a likely object boundary); also the step by which a part away from the
    /// positive points must lie above its surroundings to be kept. Default 0.01.
    pub depth_edge_m: f32,
    /// Readings less than this high above the support plane are the support itself and never the object.
    /// Default 0.003 (the sim's quilt lies 5 mm above the mattress); raise it for a noisy sensor.
    pub min_height_m: f32,
    /// The object's region is grown over readings at least this fraction of the positive points'
    /// lower-quartile height above the support: ears 7 cm up grow the head's region over the body down to
    /// about 1.5 cm, not over the flat quilt. Points on something low (a quilt) make it `min_height_m`.
    /// Default 0.2.
    pub seed_height_fraction: f32,
    /// Distance from the support plane, metres, within which a reading lies on it. Default 0.003.
    pub plane_tolerance_m: f32,
    /// Radius, full-resolution pixels, around each prompt point whose colours seed its model. Default 12.
    pub seed_radius_px: f32,
    /// Weight of log-brightness against log-chromaticity (100) in the colour models: lower tolerates more
    /// shading (a tilted or shadowed patch of one fabric), higher tells light from dark fabrics of one hue
    /// apart. Default 30.
    pub brightness_weight: f32,
    /// Without depth, a band this many full-resolution pixels wide along the image border seeds the
    /// surroundings' colour model (GrabCut's "outside the box"); 0 turns it off. Default 8.
    pub border_px: usize,
}

impl Default for SegmentParams {
    fn default() -> Self {
        SegmentParams {
            work_pixels: 20_000,
            iterations: 4,
            components: 10,
            smoothness: 20.0,
            depth_edge_m: 0.01,
            min_height_m: 0.003,
            seed_height_fraction: 0.2,
            plane_tolerance_m: 0.003,
            seed_radius_px: 12.0,
            border_px: 8,
            brightness_weight: 30.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SegmentError {
    #[error("the image is empty ({width}×{height})")]
    EmptyImage { width: u32, height: u32 },
    #[error("the {what} image is {width}×{height} but holds {len} values ({expected} expected)")]
    BadBuffer {
        what: &'static str,
        width: u32,
        height: u32,
        len: usize,
        expected: usize,
    },
    #[error(
        "the depth image is {depth_width}×{depth_height} but the rgb image is {width}×{height}"
    )]
    SizeMismatch {
        width: u32,
        height: u32,
        depth_width: u32,
        depth_height: u32,
    },
    #[error("no positive prompt point lies inside the {width}×{height} image")]
    NoPositivePoint { width: u32, height: u32 },
    #[error(transparent)]
    Truth(#[from] truth::TruthError),
    #[error("segmentation model: {0}")]
    Model(String),
    #[error("parameter {name} {requirement}, got {value}")]
    BadParam {
        name: &'static str,
        requirement: &'static str,
        value: String,
    },
}

impl SegmentParams {
    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), SegmentError> {
        let bad = |name, requirement, value: String| {
            Err(SegmentError::BadParam {
                name,
                requirement,
                value,
            })
        };
        if self.work_pixels < 64 {
            return bad(
                "work_pixels",
                "must be at least 64",
                self.work_pixels.to_string(),
            );
        }
        if !(1..=20).contains(&self.iterations) {
            return bad(
                "iterations",
                "must be in 1..=20",
                self.iterations.to_string(),
            );
        }
        if !(1..=16).contains(&self.components) {
            return bad(
                "components",
                "must be in 1..=16",
                self.components.to_string(),
            );
        }
        let in_range = |v: f32, lo: f32, hi: f32| v.is_finite() && v >= lo && v <= hi;
        if !in_range(self.smoothness, 0.0, 1000.0) {
            return bad(
                "smoothness",
                "must be in 0..=1000",
                self.smoothness.to_string(),
            );
        }
        for (name, v) in [
            ("depth_edge_m", self.depth_edge_m),
            ("min_height_m", self.min_height_m),
            ("plane_tolerance_m", self.plane_tolerance_m),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return bad(name, "must be in (0, 1] metres", v.to_string());
            }
        }
        if !in_range(self.seed_height_fraction, 0.0, 1.0) {
            return bad(
                "seed_height_fraction",
                "must be in 0..=1",
                self.seed_height_fraction.to_string(),
            );
        }
        if !in_range(self.brightness_weight, 0.0, 1000.0) {
            return bad(
                "brightness_weight",
                "must be in 0..=1000",
                self.brightness_weight.to_string(),
            );
        }
        if !in_range(self.seed_radius_px, 0.0, 200.0) {
            return bad(
                "seed_radius_px",
                "must be in 0..=200",
                self.seed_radius_px.to_string(),
            );
        }
        Ok(())
    }
}

/// Segments the object the prompt points at.
///
/// 1. The image (and depth) is box-downsampled to at most `work_pixels`; with depth, the support plane is
///    fitted ([`support_plane`]) and each pixel gets a height above it.
/// 2. The object's region is what the positive points reach over pixels high enough (see
///    [`SegmentParams::seed_height_fraction`]); outside it is background. Without depth it is the whole
///    image. Its surroundings are the raised pixels outside it (or the image border without depth).
/// 3. The object starts as the region's pixels its points reach, geodesically over colour differences,
///    before the surroundings do (without depth, also only those the border's colours cannot explain). The
///    negative points, given a region of their own by depth, claim what theirs cannot explain.
/// 4. GrabCut rounds: the object's mixture from the current object, the surroundings' from the
///    surroundings and the negative claim; a min cut with a Potts term that is cheap across colour edges
///    and depth steps.
/// 5. The boundary is re-cut at full resolution in a band one coarse pixel wide. The result keeps the
///    parts holding a positive point and, with depth, parts that lie on top of their surroundings (a foot
///    on the quilt, seen apart from the body).
///
/// Never panics; malformed input (sizes, empty images, no positive point inside the image, parameters out of
/// range) is an error. Invalid depth readings (≤ 0, NaN, ∞) are simply unknown.
pub fn segment(
    rgb: &RgbImage,
    depth: Option<&DepthImage>,
    prompt: &Prompt,
    params: &SegmentParams,
) -> Result<Mask, SegmentError> {
    params.validate()?;
    let (width, height) = (rgb.width, rgb.height);
    if width == 0 || height == 0 {
        return Err(SegmentError::EmptyImage { width, height });
    }
    let pixels = (width as usize)
        .checked_mul(height as usize)
        .ok_or(SegmentError::EmptyImage { width, height })?;
    let expected = pixels.saturating_mul(3);
    if rgb.data.len() != expected {
        return Err(SegmentError::BadBuffer {
            what: "rgb",
            width,
            height,
            len: rgb.data.len(),
            expected,
        });
    }
    if let Some(d) = depth {
        if d.width != width || d.height != height {
            return Err(SegmentError::SizeMismatch {
                width,
                height,
                depth_width: d.width,
                depth_height: d.height,
            });
        }
        if d.data.len() != pixels {
            return Err(SegmentError::BadBuffer {
                what: "depth",
                width,
                height,
                len: d.data.len(),
                expected: pixels,
            });
        }
    }
    let inside = |points: &[[f32; 2]]| -> Vec<(usize, usize)> {
        points
            .iter()
            .filter(|[x, y]| {
                x.is_finite()
                    && y.is_finite()
                    && *x >= 0.0
                    && *y >= 0.0
                    && *x < width as f32
                    && *y < height as f32
            })
            .map(|[x, y]| {
                (
                    (*x as usize).min(width as usize - 1),
                    (*y as usize).min(height as usize - 1),
                )
            })
            .collect()
    };
    let positive = inside(&prompt.positive);
    let negative = inside(&prompt.negative);
    if positive.is_empty() {
        return Err(SegmentError::NoPositivePoint { width, height });
    }
    let data = pipeline::run(
        rgb,
        depth.map(|d| d.data.as_slice()),
        &positive,
        &negative,
        params,
    );
    Ok(Mask {
        width,
        height,
        data,
    })
}

/// The support plane (mattress, table) of a depth image: the farthest plane that carries a good share of
/// the readings; `None` when there is none (too few valid readings, no dominant plane) or the sizes are
/// inconsistent. `tolerance_m` is how far from the plane a reading may lie and still be on it.
pub fn support_plane(depth: &DepthImage, tolerance_m: f32) -> Option<SupportPlane> {
    let pixels = (depth.width as usize).checked_mul(depth.height as usize)?;
    if pixels == 0 || depth.data.len() != pixels {
        return None;
    }
    let readings = raster::plane_readings(depth.width as usize, depth.height as usize, &depth.data);
    plane::find_support_plane(&readings, tolerance_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 96×72, camera 1 m above a floor: a sheet 5 mm up over the left half and, on it, a box 6 cm up,
    /// the same colour as the sheet. Only depth tells the box from the sheet.
    fn scene() -> (RgbImage, DepthImage, Vec<bool>) {
        let (w, h) = (96u32, 72u32);
        let mut rgb = Vec::new();
        let mut depth = Vec::new();
        let mut is_box = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let on_box = (30..54).contains(&x) && (24..44).contains(&y);
                let on_sheet = x < 48;
                let stripe = if (x / 3 + y / 3) % 2 == 0 { 0 } else { 25 };
                rgb.extend(if on_box || on_sheet {
                    [200 - stripe, 60, 60]
                } else {
                    [90, 90, 200 - stripe]
                });
                depth.push(if on_box {
                    0.94
                } else if on_sheet {
                    0.995
                } else {
                    1.0
                });
                is_box.push(on_box);
            }
        }
        let rgb = RgbImage {
            width: w,
            height: h,
            data: rgb,
        };
        let depth = DepthImage {
            width: w,
            height: h,
            data: depth,
        };
        (rgb, depth, is_box)
    }

    #[test]
    fn depth_separates_an_object_from_a_same_coloured_surface_it_stands_on() {
        let (rgb, depth, is_box) = scene();
        let prompt = Prompt {
            positive: vec![[42.0, 34.0]],
            negative: vec![],
        };
        let mask = segment(&rgb, Some(&depth), &prompt, &SegmentParams::default()).unwrap();
        let wrong = mask
            .data
            .iter()
            .zip(&is_box)
            .filter(|(m, b)| (**m == 1) != **b)
            .count();
        assert_eq!(wrong, 0);
    }

    #[test]
    fn without_depth_colour_finds_a_plain_square() {
        let (w, h) = (64u32, 48u32);
        let inside = |x: u32, y: u32| (20..40).contains(&x) && (10..30).contains(&y);
        let data = (0..w * h)
            .flat_map(|k| {
                let (x, y) = (k % w, k / w);
                let grain = ((x * 7 + y * 13) % 5) as u8;
                if inside(x, y) {
                    [220 - grain, 40, 40]
                } else {
                    [40, 60 + grain, 200]
                }
            })
            .collect();
        let rgb = RgbImage {
            width: w,
            height: h,
            data,
        };
        let prompt = Prompt {
            positive: vec![[30.0, 20.0]],
            negative: vec![[5.0, 40.0]],
        };
        let mask = segment(&rgb, None, &prompt, &SegmentParams::default()).unwrap();
        for (k, &m) in mask.data.iter().enumerate() {
            let (x, y) = (k as u32 % w, k as u32 / w);
            assert_eq!(m == 1, inside(x, y), "pixel ({x}, {y})");
        }
    }

    #[test]
    fn parameters_out_of_range_are_named() {
        assert!(SegmentParams::default().validate().is_ok());
        let e = SegmentParams {
            iterations: 0,
            ..SegmentParams::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().starts_with("parameter iterations"), "{e}");
    }
}
