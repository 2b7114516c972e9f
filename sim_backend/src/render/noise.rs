//! Stateless hashing and noise. Everything is a pure function of its inputs, so frames are
//! reproducible byte for byte and pixels can be shaded in any order.

use std::sync::OnceLock;

/// SplitMix64's finaliser: a cheap, well-mixed 64-bit hash.
#[inline(always)]
pub(crate) fn mix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and two lattice coordinates. 32-bit (Wellons' "lowbias32" finaliser): texture cells
/// and lattice values need far fewer bits than the sensor noise, and it is called per pixel.
#[inline(always)]
pub(crate) fn hash2(seed: u64, x: i32, y: i32) -> u32 {
    let mut h = (seed ^ (seed >> 32)) as u32
        ^ (x as u32).wrapping_mul(0x8DA6_B343)
        ^ (y as u32).wrapping_mul(0xD816_3841);
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846C_A68B);
    h ^ (h >> 16)
}

/// Uniform in [0, 1) from the top 24 bits (exactly representable in f32).
#[inline(always)]
pub(crate) fn unit(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// An approximately standard-normal sample from 40 hash bits: the Irwin–Hall sum of four 10-bit
/// uniforms, rescaled to unit variance. Far cheaper than Box–Muller (no log/sqrt/cos per pixel) and
/// bounded at ±3.5σ, which is harmless for sensor noise.
#[inline(always)]
pub(crate) fn gaussian(bits: u64) -> f32 {
    const MASK: u64 = 0x3FF;
    let sum = (bits & MASK) + ((bits >> 10) & MASK) + ((bits >> 20) & MASK) + ((bits >> 30) & MASK);
    // Four uniforms on {0..1023}/1023: mean 2, variance ≈ 1/3.
    (sum as f32 * (1.0 / 1023.0) - 2.0) * 1.732_050_8
}

/// Side of the value-noise lattice table; the noise repeats every this many lattice cells.
const LATTICE_SIDE: usize = 256;

/// Hashed lattice values, computed once per process: a table lookup is several times cheaper than
/// hashing four corners per sample, and texture lookups are the bulk of shading time.
fn lattice() -> &'static [u8; LATTICE_SIDE * LATTICE_SIDE] {
    // A fixed-size array, so masked indices need no bounds checks.
    static TABLE: OnceLock<Box<[u8; LATTICE_SIDE * LATTICE_SIDE]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut table = Box::new([0u8; LATTICE_SIDE * LATTICE_SIDE]);
        for (k, value) in table.iter_mut().enumerate() {
            let (x, y) = ((k % LATTICE_SIDE) as i32, (k / LATTICE_SIDE) as i32);
            *value = (hash2(0x1A77_1CE5, x, y) >> 24) as u8;
        }
        table
    })
}

/// Smooth value noise in [0, 1]: lattice values blended with smoothstep weights, so it is continuous
/// (no pixel-to-pixel jumps) yet cheap. Independent fields read the shared lattice at different
/// `offset`s (low byte: x, next byte: y), e.g. from [`noise_offset`].
#[inline]
pub(crate) fn value_noise(offset: u32, x: f32, y: f32) -> f32 {
    let table = lattice();
    let (ix, fx) = floor_split(x);
    let (iy, fy) = floor_split(y);
    let ix = ix.wrapping_add((offset & 0xFF) as i32) as usize;
    let iy = iy.wrapping_add(((offset >> 8) & 0xFF) as i32) as usize;
    let tx = smoothstep(x - fx);
    let ty = smoothstep(y - fy);
    let mask = LATTICE_SIDE - 1;
    let at = |cx: usize, cy: usize| f32::from(table[(cy & mask) * LATTICE_SIDE + (cx & mask)]);
    let v00 = at(ix, iy);
    let v10 = at(ix.wrapping_add(1), iy);
    let v01 = at(ix, iy.wrapping_add(1));
    let v11 = at(ix.wrapping_add(1), iy.wrapping_add(1));
    let top = v00 + (v10 - v00) * tx;
    let bottom = v01 + (v11 - v01) * tx;
    (top + (bottom - top) * ty) * (1.0 / 255.0)
}

/// A lattice offset for [`value_noise`] drawn from a seed.
pub(crate) fn noise_offset(seed: u64) -> u32 {
    hash2(seed, 0x0FF5, 0xE7)
}

/// `x.floor()` without a libm call (the baseline x86-64 target lacks SSE4.1 rounding, so `floor` is a
/// function call, too slow per pixel). Exact for |x| < 2³¹; beyond that it saturates, NaN gives NaN.
#[inline(always)]
pub(crate) fn floor_fast(x: f32) -> f32 {
    let truncated = x as i32 as f32;
    if truncated > x {
        truncated - 1.0
    } else if x.is_nan() {
        x
    } else {
        truncated
    }
}

/// floor(x) as both an integer and a float, from one conversion (see [`floor_fast`]; NaN gives 0).
#[inline(always)]
fn floor_split(x: f32) -> (i32, f32) {
    // `as i32` saturates on huge values and maps NaN to 0: never panics.
    let truncated = x as i32;
    let back = truncated as f32;
    if back > x {
        (truncated.wrapping_sub(1), back - 1.0)
    } else {
        (truncated, back)
    }
}

/// `x − floor(x)`, in [0, 1) (see [`floor_fast`]).
#[inline(always)]
pub(crate) fn fract_fast(x: f32) -> f32 {
    x - floor_fast(x)
}

#[inline(always)]
fn smoothstep(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}
