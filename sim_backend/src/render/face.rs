//! The infant's face and hair, painted in the head's frame: uv are head-frame metres (x toward the
//! infant's left, y toward the crown; see `body::face`), so the face turns with the head. A sleeping
//! infant: closed eyes (a dark, downward-curved lash line under a shaded lid), faint brows, nostrils, lips
//! with the line between them, rosy cheeks, and hair above a hairline. Features are drawn bold enough to
//! survive the camera's ~0.5 px per millimetre.

use super::noise::value_noise;
use crate::body::face::{EYE, MOUTH, NOSE};

type Rgb = [f32; 3];

/// Feature sizes (head-frame metres); features are mirrored for the right side.
const EYE_HALF_WIDTH: f32 = 0.012;
const BROW_RISE: f32 = 0.014;
const NOSTRIL: [f32; 2] = [0.0048, NOSE[1] - 0.0075];

#[derive(Clone, Debug)]
pub(crate) struct FaceTexture {
    pub(crate) skin: Rgb,
    pub(crate) hair: Rgb,
    pub(crate) lips: Rgb,
    /// 0 bald .. 1 a full head of hair.
    pub(crate) hair_cover: f32,
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    let t = t.clamp(0.0, 1.0);
    [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * t)
}

fn times(c: Rgb, s: f32) -> Rgb {
    c.map(|x| x * s)
}

/// 1 inside a band of half-width `half` around 0, falling to 0 over `soft` beyond it.
fn band(distance: f32, half: f32, soft: f32) -> f32 {
    (1.0 - (distance.abs() - half) / soft).clamp(0.0, 1.0)
}

impl FaceTexture {
    pub(crate) fn sample(&self, x: f32, y: f32) -> Rgb {
        let mut c = self.skin;
        // Cheeks a little rosier, the eye sockets a little shadowed: shape a pose model can read.
        for side in [1.0f32, -1.0] {
            let (cx, cy) = (x - side * 0.031, y + 0.017);
            let cheek = 1.0 - ((cx * cx + cy * cy).sqrt() / 0.016).min(1.0);
            c = mix(c, self.lips, 0.22 * cheek);
            let (ex, ey) = (x - side * EYE[0], y - EYE[1] - 0.002);
            let socket = 1.0
                - ((ex / 0.016).powi(2) + (ey / 0.011).powi(2))
                    .sqrt()
                    .min(1.0);
            c = times(c, 1.0 - 0.12 * socket);
        }
        let ax = x.abs();
        let d = ax - EYE[0];
        if d.abs() < EYE_HALF_WIDTH + 0.002 {
            let across = (d / EYE_HALF_WIDTH).clamp(-1.0, 1.0);
            let bow = 1.0 - across * across;
            // The closed lid, a shade darker above the lash line.
            let line = EYE[1] - 0.0032 * bow;
            let lid_top = line + 0.0065 * bow;
            if y > line && y < lid_top {
                c = times(mix(c, self.lips, 0.15), 0.9);
            }
            let lashes = mix(self.hair, [0.05, 0.04, 0.04], 0.7);
            let w = band(y - line + 0.0007, 0.0014, 0.0006) * band(d, EYE_HALF_WIDTH, 0.0015);
            c = mix(c, lashes, 0.92 * w);
            // Brows: faint in an infant, a soft arc of the hair's colour.
            let brow = EYE[1] + BROW_RISE + 0.0028 * (1.0 - (d / 0.0125).powi(2)).max(0.0);
            let bw = band(y - brow, 0.0014, 0.0008) * band(d + 0.001, 0.0115, 0.002);
            c = mix(c, times(self.hair, 0.6), 0.7 * bw);
        }
        // Nostrils.
        let (nx, ny) = (ax - NOSTRIL[0], y - NOSTRIL[1]);
        if nx * nx + ny * ny < 0.0021 * 0.0021 {
            c = times(c, 0.45);
        }
        // Lips, and the dark line where they meet (a little smile in it).
        let (mx, my) = (x - MOUTH[0], y - MOUTH[1]);
        let lip = (mx / 0.013).powi(2) + (my / 0.0062).powi(2);
        if lip < 1.0 {
            c = mix(c, self.lips, 0.9 * (1.0 - lip).sqrt().min(1.0) + 0.1);
            let meet = 0.0012 * (1.0 - (mx / 0.0125).powi(2));
            let w = band(my - meet, 0.0007, 0.0005) * band(mx, 0.011, 0.0015);
            c = mix(c, times(self.lips, 0.4), w);
        }
        // Hair above a hairline that dips at the temples; strands run toward the crown.
        let hairline = 0.036 - 5.0 * x * x;
        let edge = ((y - hairline) / 0.006).clamp(0.0, 1.0);
        if edge > 0.0 {
            let strands = 0.75 + 0.45 * value_noise(0x8E33, x * 600.0, y * 60.0);
            let density =
                self.hair_cover * edge * (0.7 + 0.3 * value_noise(0x41A1, x * 90.0, y * 90.0));
            c = mix(c, times(self.hair, strands), density);
        }
        c
    }
}
