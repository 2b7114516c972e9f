//! How much of the lower face shows something other than skin: the face guard's check that does not lean on
//! the quilt mask. A segmenter can take a quilt lying over the body for the infant (its mask then stops short
//! of the chin), but a quilt at the mouth still hides the skin there, and the camera sees that directly.

use tuck_api::RgbImage;

/// A pixel counts as not skin when its chromaticity (r, g over r + g + b) lies farther than this from the
/// cheeks' (skin tones differ mostly in brightness, not in chromaticity; lips and quilt prints do differ).
const CHROMA_TOLERANCE: f64 = 0.045;
/// … or when it is darker or brighter than the cheeks by more than these factors (shade under the chin,
/// the lamp's sheen).
const BRIGHTNESS_RANGE: (f64, f64) = (0.45, 1.8);

/// The face's skin colour: the median of small patches on both cheeks (half-way from the nose to each seen
/// ear, or beside the nose across the body axis); `None` when nothing there looks like skin (red over green
/// over blue, as every skin tone is), i.e. something covers the cheeks.
pub fn cheek_colour(
    rgb: &RgbImage,
    nose: [f64; 2],
    ears: &[[f64; 2]],
    across: [f64; 2],
    reach: f64,
) -> Option<[f64; 3]> {
    let centres: Vec<[f64; 2]> = if ears.is_empty() {
        [-0.5, 0.5]
            .iter()
            .map(|s| {
                [
                    nose[0] + across[0] * reach * s,
                    nose[1] + across[1] * reach * s,
                ]
            })
            .collect()
    } else {
        ears.iter()
            .map(|e| [(nose[0] + e[0]) / 2.0, (nose[1] + e[1]) / 2.0])
            .collect()
    };
    let mut samples: Vec<[f64; 3]> = Vec::new();
    for c in centres {
        for dy in -2..=2 {
            for dx in -2..=2 {
                if let Some(p) = pixel(rgb, c[0] + f64::from(dx), c[1] + f64::from(dy)) {
                    if is_skin_like(p) {
                        samples.push(p);
                    }
                }
            }
        }
    }
    if samples.len() < 10 {
        return None;
    }
    let mut median = [0.0; 3];
    for (ch, m) in median.iter_mut().enumerate() {
        let mut v: Vec<f64> = samples.iter().map(|p| p[ch]).collect();
        v.sort_by(f64::total_cmp);
        *m = v[v.len() / 2];
    }
    Some(median)
}

/// The share of the pixels on the chin's side of the nose (within `radius`, toward `feet`) whose colour is
/// not the cheeks' `skin`; `None` when the zone holds no pixel of the image.
pub fn not_skin_share(
    rgb: &RgbImage,
    nose: [f64; 2],
    feet: [f64; 2],
    radius: f64,
    skin: [f64; 3],
) -> Option<f64> {
    let r = radius.ceil() as i64;
    let (mut total, mut other) = (0usize, 0usize);
    for dy in -r..=r {
        for dx in -r..=r {
            let (fx, fy) = (dx as f64, dy as f64);
            let d = fx.hypot(fy);
            // The chin's side: past the nose toward the shoulders, within a cone of about ±60°.
            if d > radius || d < 1.0 || fx * feet[0] + fy * feet[1] < 0.5 * d {
                continue;
            }
            let Some(p) = pixel(rgb, nose[0] + fx, nose[1] + fy) else {
                continue;
            };
            total += 1;
            if !same_skin(p, skin) {
                other += 1;
            }
        }
    }
    (total > 0).then(|| other as f64 / total as f64)
}

fn pixel(rgb: &RgbImage, x: f64, y: f64) -> Option<[f64; 3]> {
    if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
        return None;
    }
    let (x, y) = (x as usize, y as usize);
    let (w, h) = (rgb.width as usize, rgb.height as usize);
    if x >= w || y >= h {
        return None;
    }
    let i = 3 * (y * w + x);
    let d = rgb.data.get(i..i + 3)?;
    Some([f64::from(d[0]), f64::from(d[1]), f64::from(d[2])])
}

fn is_skin_like(p: [f64; 3]) -> bool {
    p[0] >= p[1] && p[1] >= p[2] - 4.0 && p[0] - p[2] > 12.0
}

fn chroma(p: [f64; 3]) -> (f64, f64, f64) {
    let sum = (p[0] + p[1] + p[2]).max(1.0);
    (p[0] / sum, p[1] / sum, sum)
}

fn same_skin(p: [f64; 3], skin: [f64; 3]) -> bool {
    let (r, g, s) = chroma(p);
    let (sr, sg, ss) = chroma(skin);
    let ratio = s / ss.max(1.0);
    (r - sr).hypot(g - sg) <= CHROMA_TOLERANCE
        && (BRIGHTNESS_RANGE.0..=BRIGHTNESS_RANGE.1).contains(&ratio)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 60×60 face of one skin colour with a band of `cover` from row `from` down.
    fn image(skin: [u8; 3], cover: [u8; 3], from: u32) -> RgbImage {
        let mut data = Vec::new();
        for y in 0..60u32 {
            for _ in 0..60 {
                data.extend_from_slice(if y >= from { &cover } else { &skin });
            }
        }
        RgbImage {
            width: 60,
            height: 60,
            data,
        }
    }

    #[test]
    fn skin_of_any_tone_is_skin_and_a_quilt_at_the_chin_is_not() {
        for tone in [
            [241, 194, 167],
            [198, 134, 100],
            [141, 85, 60],
            [80, 50, 35],
        ] {
            let clear = image(tone, tone, 60);
            let skin = cheek_colour(
                &clear,
                [30.0, 20.0],
                &[[20.0, 20.0], [40.0, 20.0]],
                [1.0, 0.0],
                10.0,
            )
            .expect("the cheeks are skin");
            assert_eq!(
                not_skin_share(&clear, [30.0, 20.0], [0.0, 1.0], 20.0, skin),
                Some(0.0)
            );
            // A blue-and-white quilt from 8 px below the nose down.
            let covered = image(tone, [90, 120, 200], 28);
            let share = not_skin_share(&covered, [30.0, 20.0], [0.0, 1.0], 20.0, skin).unwrap();
            assert!(share > 0.5, "{tone:?}: {share}");
        }
        // Cheeks under a green quilt: no skin to compare with.
        let green = image([90, 160, 90], [90, 160, 90], 60);
        assert_eq!(
            cheek_colour(&green, [30.0, 20.0], &[], [1.0, 0.0], 10.0),
            None
        );
    }
}
