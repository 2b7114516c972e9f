//! Surface materials and their procedural textures. Patterns are deliberately busy where real fabrics
//! are (quilts, sheets, sleepsuits), so colour and edge segmentation are tested fairly, and near-uniform
//! where real surfaces are (skin).

use super::face::FaceTexture;
use super::noise::{floor_fast, fract_fast, hash2, mix64, noise_offset, unit, value_noise};

/// What a mesh is made of; decides its albedo at each uv.
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    /// Patterned quilt: patchwork checks, stripes or gingham with small motifs and quilting stitches, and a
    /// border band near the edges; uv in 0..1 over the whole quilt. Colours and pattern chosen from `seed`.
    Quilt {
        seed: u64,
    },
    /// Fitted sheet on the mattress, light with a subtle print; uv in metres.
    Sheet {
        seed: u64,
    },
    Skin {
        tone: [u8; 3],
    },
    /// Sleepsuit fabric with a small print (dots or stripes); uv in metres along the surface.
    Clothing {
        base: [u8; 3],
        print: [u8; 3],
    },
    Hair {
        color: [u8; 3],
    },
    /// Skin with the infant's face and hair painted on; uv are head-frame metres (see `face.rs`).
    Face {
        skin: [u8; 3],
        hair: [u8; 3],
        lips: [u8; 3],
        /// 0 bald .. 1 a full head of hair.
        hair_cover: f32,
    },
}

/// A sleepsuit's print.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Print {
    Plain,
    Dots,
    Stripes,
    Checks,
}

type Rgb = [f32; 3];

/// A material with its seed-derived parameters worked out once per render, not once per pixel.
#[derive(Clone, Debug)]
pub(crate) enum Texture {
    Quilt(QuiltTexture),
    Sheet(SheetTexture),
    Skin {
        tone: Rgb,
    },
    Clothing {
        base: Rgb,
        print: Rgb,
        pattern: Print,
    },
    Hair {
        color: Rgb,
    },
    Face(FaceTexture),
}

impl Texture {
    pub(crate) fn new(material: &Material) -> Texture {
        match material {
            Material::Quilt { seed } => Texture::Quilt(QuiltTexture::new(*seed)),
            Material::Sheet { seed } => Texture::Sheet(SheetTexture::new(*seed)),
            Material::Skin { tone } => Texture::Skin { tone: rgb(*tone) },
            Material::Clothing { base, print } => Texture::Clothing {
                base: rgb(*base),
                print: rgb(*print),
                // No seed to draw from: let the colours pick the print so each sleepsuit stays the same.
                pattern: match mix64(u64::from_le_bytes([
                    base[0], base[1], base[2], print[0], print[1], print[2], 0, 0,
                ])) % 4
                {
                    0 => Print::Plain,
                    1 => Print::Dots,
                    2 => Print::Stripes,
                    _ => Print::Checks,
                },
            },
            Material::Hair { color } => Texture::Hair { color: rgb(*color) },
            Material::Face {
                skin,
                hair,
                lips,
                hair_cover,
            } => Texture::Face(FaceTexture {
                skin: rgb(*skin),
                hair: rgb(*hair),
                lips: rgb(*lips),
                hair_cover: if hair_cover.is_finite() {
                    hair_cover.clamp(0.0, 1.0)
                } else {
                    0.0
                },
            }),
        }
    }

    /// Strength of the surface's sheen (a specular highlight, 0: matte): skin shines a little, which
    /// shows a face's relief (nose, cheeks, brow) as a photograph does; fabric and hair are matte.
    pub(crate) fn sheen(&self) -> f32 {
        match self {
            Texture::Skin { .. } | Texture::Face(_) => 0.22,
            _ => 0.0,
        }
    }

    /// Albedo in 0..1 at texture coordinate `uv`.
    pub(crate) fn sample(&self, uv: [f32; 2]) -> Rgb {
        let [u, v] = uv;
        match self {
            Texture::Quilt(quilt) => quilt.sample(u, v),
            Texture::Sheet(sheet) => sheet.sample(u, v),
            // Skin is smooth: only a faint, large-scale blotchiness (a few centimetres).
            Texture::Skin { tone } => times(
                *tone,
                0.985 + 0.03 * value_noise(0x0B17, u * 20.0, v * 20.0),
            ),
            Texture::Clothing {
                base,
                print,
                pattern,
            } => {
                let printed = match pattern {
                    Print::Plain => false,
                    Print::Stripes => fract_fast(v / 0.014) < 0.4,
                    Print::Dots => staggered_cell(u, v, 0.02).0 < 0.25 * 0.25,
                    Print::Checks => {
                        (floor_fast(u / 0.012) as i32 + floor_fast(v / 0.012) as i32) & 1 == 0
                    }
                };
                let knit = 0.95 + 0.08 * value_noise(0x2D5A, u * 250.0, v * 250.0);
                times(if printed { *print } else { *base }, knit)
            }
            // Strands run along v: noise stretched along it, fine across it.
            Texture::Hair { color } => times(
                *color,
                0.8 + 0.35 * value_noise(0x8E33, u * 667.0, v * 40.0),
            ),
            Texture::Face(face) => face.sample(u, v),
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum QuiltStyle {
    Patchwork,
    Stripes,
    Gingham,
}

#[derive(Clone, Debug)]
pub(crate) struct QuiltTexture {
    seed: u64,
    /// Lattice offset of the fabric mottling.
    noise: u32,
    style: QuiltStyle,
    palette: [Rgb; 4],
    light: Rgb,
    motif: Rgb,
    border: Rgb,
    /// Patches (or stripe pairs, or gingham repeats) across the inner field.
    cells: f32,
    /// Width of the border band in uv units.
    border_width: f32,
}

impl QuiltTexture {
    fn new(seed: u64) -> QuiltTexture {
        let mut dice = Dice::new(seed);
        let hue = dice.unit();
        // Neighbouring and opposite hues: harmonious, but distinct enough to segment.
        let offsets = [0.0, 0.08, 0.45, 0.6];
        let palette = offsets.map(|offset| {
            hsv(
                hue + offset + 0.04 * dice.unit(),
                0.45 + 0.3 * dice.unit(),
                0.55 + 0.35 * dice.unit(),
            )
        });
        let light = hsv(
            hue + 0.1,
            0.08 + 0.07 * dice.unit(),
            0.93 + 0.04 * dice.unit(),
        );
        let motif = hsv(hue + 0.5, 0.7, 0.75);
        let border = times(palette[0], 0.7);
        let style = match dice.next() % 3 {
            0 => QuiltStyle::Patchwork,
            1 => QuiltStyle::Stripes,
            _ => QuiltStyle::Gingham,
        };
        QuiltTexture {
            seed,
            noise: noise_offset(seed),
            style,
            palette,
            light,
            motif,
            border,
            cells: (5 + dice.next() % 4) as f32,
            border_width: 0.05 + 0.03 * dice.unit(),
        }
    }

    fn sample(&self, u: f32, v: f32) -> Rgb {
        // Fabric mottling at two scales so flat areas are not perfectly flat.
        let mottle = 0.95
            + 0.07 * value_noise(self.noise, u * 45.0, v * 45.0)
            + 0.03 * value_noise(self.noise ^ 0x8080, u * 160.0, v * 160.0);
        let edge = u.min(1.0 - u).min(v).min(1.0 - v);
        let bw = self.border_width;
        let colour = if edge < bw {
            // The binding, with a light stripe running along its middle.
            if (edge / bw - 0.5).abs() < 0.1 {
                self.light
            } else {
                self.border
            }
        } else if edge < bw + 0.005 {
            // Piping where the field meets the border.
            self.light
        } else {
            let inner = 1.0 - 2.0 * bw;
            self.field((u - bw) / inner, (v - bw) / inner)
        };
        times(colour, mottle)
    }

    /// The pattern inside the border; (u, v) in 0..1 over the field.
    fn field(&self, u: f32, v: f32) -> Rgb {
        match self.style {
            QuiltStyle::Patchwork => {
                let (cu, cv) = (u * self.cells, v * self.cells);
                let (ci, cj) = (floor_fast(cu), floor_fast(cv));
                let (fu, fv) = (cu - ci, cv - cj);
                let h = hash2(self.seed, ci as i32, cj as i32);
                let coloured = (ci as i32).wrapping_add(cj as i32) & 1 == 0;
                let mut colour = if coloured {
                    let c = self.palette[(h % 4) as usize];
                    // Half the coloured patches carry fine diagonal stripes.
                    if (h >> 8) & 1 == 1 && fract_fast((fu + fv) * 6.0) < 0.25 {
                        times(c, 0.8)
                    } else {
                        c
                    }
                } else {
                    self.flower(fu - 0.5, fv - 0.5, self.palette[((h >> 4) % 4) as usize])
                };
                // Dashed quilting stitches along the patch seams.
                let seam = fu.min(1.0 - fu).min(fv).min(1.0 - fv);
                if seam < 0.025 && fract_fast((cu + cv) * 4.0) < 0.55 {
                    colour = times(colour, 0.7);
                }
                colour
            }
            QuiltStyle::Stripes => {
                let band = v * self.cells * 2.0;
                let index = floor_fast(band);
                let along = band - index;
                if !(0.06..=0.94).contains(&along) {
                    // Pinstripe between bands.
                    return times(self.border, 0.9);
                }
                if (index as i32) & 1 == 0 {
                    self.palette[(hash2(self.seed, index as i32, 7) % 4) as usize]
                } else {
                    // Light bands carry a row of dots.
                    let x = fract_fast(u * self.cells * 4.0) - 0.5;
                    let y = (along - 0.5) * 0.5;
                    if x * x + y * y < 0.2 * 0.2 {
                        self.motif
                    } else {
                        self.light
                    }
                }
            }
            QuiltStyle::Gingham => {
                let across = floor_fast(u * self.cells * 3.0) as i32 & 1;
                let down = floor_fast(v * self.cells * 3.0) as i32 & 1;
                let dark = self.palette[0];
                match (across, down) {
                    (1, 1) => dark,
                    (0, 0) => {
                        // Tiny motif dots in the light squares.
                        let x = fract_fast(u * self.cells * 3.0) - 0.5;
                        let y = fract_fast(v * self.cells * 3.0) - 0.5;
                        if x * x + y * y < 0.18 * 0.18 {
                            self.palette[2]
                        } else {
                            self.light
                        }
                    }
                    _ => mix(dark, self.light, 0.5),
                }
            }
        }
    }

    /// A four-petal flower on a light patch; (x, y) relative to the patch centre.
    fn flower(&self, x: f32, y: f32, heart: Rgb) -> Rgb {
        if x * x + y * y < 0.07 * 0.07 {
            return heart;
        }
        const PETALS: [(f32, f32); 4] = [(0.16, 0.0), (-0.16, 0.0), (0.0, 0.16), (0.0, -0.16)];
        for (px, py) in PETALS {
            let (dx, dy) = (x - px, y - py);
            if dx * dx + dy * dy < 0.1 * 0.1 {
                return self.motif;
            }
        }
        self.light
    }
}

#[derive(Clone, Copy, Debug)]
enum SheetPrint {
    Dots,
    Crosses,
    Rings,
}

#[derive(Clone, Debug)]
pub(crate) struct SheetTexture {
    base: Rgb,
    print: Rgb,
    motif: SheetPrint,
    /// Motif spacing, metres.
    spacing: f32,
}

impl SheetTexture {
    fn new(seed: u64) -> SheetTexture {
        let mut dice = Dice::new(seed ^ 0x5EE7);
        // Nursery sheets: cream, white or pastel.
        let hue = dice.unit();
        let saturation = 0.03 + 0.12 * dice.unit();
        let base = hsv(hue, saturation, 0.9 + 0.07 * dice.unit());
        // Subtle: a slightly deeper shade of the base.
        let print = hsv(hue, saturation + 0.2, 0.78);
        let motif = match dice.next() % 3 {
            0 => SheetPrint::Dots,
            1 => SheetPrint::Crosses,
            _ => SheetPrint::Rings,
        };
        SheetTexture {
            base,
            print,
            motif,
            spacing: 0.035 + 0.015 * dice.unit(),
        }
    }

    fn sample(&self, u: f32, v: f32) -> Rgb {
        let (r2, x, y) = staggered_cell(u, v, self.spacing);
        let printed = match self.motif {
            SheetPrint::Dots => r2 < 0.12 * 0.12,
            SheetPrint::Crosses => {
                (x.abs() < 0.05 && y.abs() < 0.2) || (y.abs() < 0.05 && x.abs() < 0.2)
            }
            SheetPrint::Rings => (0.1 * 0.1..0.16 * 0.16).contains(&r2),
        };
        let mottle = 0.975 + 0.05 * value_noise(0xC14D, u * 67.0, v * 67.0);
        times(if printed { self.print } else { self.base }, mottle)
    }
}

/// Position within a staggered (brick-offset) grid of `spacing`-sized cells: (r², x, y) relative to the
/// cell centre, in cell units (−0.5..0.5).
#[inline]
fn staggered_cell(u: f32, v: f32, spacing: f32) -> (f32, f32, f32) {
    let gy = v / spacing;
    let row = floor_fast(gy);
    let offset = if (row as i32) & 1 == 1 { 0.5 } else { 0.0 };
    let x = fract_fast(u / spacing + offset) - 0.5;
    let y = gy - row - 0.5;
    (x * x + y * y, x, y)
}

/// A tiny deterministic generator for drawing a material's parameters from its seed.
struct Dice(u64);

impl Dice {
    fn new(seed: u64) -> Dice {
        Dice(mix64(seed))
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(1);
        mix64(self.0)
    }
    fn unit(&mut self) -> f32 {
        unit(self.next())
    }
}

fn rgb(c: [u8; 3]) -> Rgb {
    c.map(|x| f32::from(x) / 255.0)
}

#[inline(always)]
fn times(c: Rgb, s: f32) -> Rgb {
    [c[0] * s, c[1] * s, c[2] * s]
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// HSV (hue wraps, saturation and value clamped to 0..1) to RGB in 0..1.
pub(crate) fn hsv(hue: f32, saturation: f32, value: f32) -> Rgb {
    let h = fract_fast(hue) * 6.0;
    let s = saturation.clamp(0.0, 1.0);
    let v = value.clamp(0.0, 1.0);
    let sector = floor_fast(h);
    let f = h - sector;
    let p = v * (1.0 - s);
    let q = v * (1.0 - s * f);
    let t = v * (1.0 - s * (1.0 - f));
    match sector as i32 {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}
