//! The segmentation itself, on validated input (see [`crate::segment`] for the steps).

use crate::claim::{fit, fit_balanced, Grower, Growth};
use crate::gmm::{Feature, Gmm};
use crate::grid::{Grid, Hard, Steps};
use crate::parts::{distance_to_outline, keep_parts, stands_out};
use crate::plane::{find_support_plane, SupportPlane};
use crate::raster::{flood, plane_readings, work_factor, Coarse, Colour};
use crate::SegmentParams;
use tuck_api::RgbImage;

/// With depth, parts of the result that hold no positive point are kept from this share of the image up
/// (a hand lying on the quilt is about 0.1 %), when they lie on top of their surroundings.
const MIN_PART_FRACTION: f32 = 0.0005;
/// Which of the positive points' heights sets the region's height gate (0 = the lowest): the object's
/// lower prompted parts set it, not one stray reading.
const SEED_HEIGHT_QUANTILE: f32 = 0.25;
/// Fewer ring samples than this at full resolution and the coarse models are used instead.
const MIN_RING_SAMPLES: usize = 50;

/// What depth contributes once the support plane is known and the positive points stand on something.
struct DepthCues {
    plane: SupportPlane,
    /// Pixels lower than this above the support are outside the object's region.
    gate_m: f32,
    min_height_m: f32,
}

pub fn run(
    rgb: &RgbImage,
    depth: Option<&[f32]>,
    positive: &[(usize, usize)],
    negative: &[(usize, usize)],
    params: &SegmentParams,
) -> Vec<u8> {
    let (width, height) = (rgb.width as usize, rgb.height as usize);
    let factor = work_factor(width, height, params.work_pixels);
    let coarse = Coarse::build(&rgb.data, depth, width, height, factor);
    let (cw, ch) = (coarse.width, coarse.height);
    let n = cw * ch;
    let colours: Vec<Feature> = coarse
        .colour
        .iter()
        .map(|&c| colour_feature(c, params))
        .collect();

    let cues = depth.and_then(|d| depth_cues(d, width, positive, params));
    // Height of each coarse pixel's highest reading, so a thin raised edge is not averaged away.
    let height_top: Vec<f32> = match &cues {
        Some(c) => (0..n)
            .map(|i| {
                let (u, v) = coarse.centre(i);
                c.plane
                    .height(u, v, coarse.depth_near[i])
                    .unwrap_or(f32::NAN)
            })
            .collect(),
        None => vec![f32::NAN; n],
    };
    let is_support: Vec<bool> = height_top
        .iter()
        .map(|&h| cues.as_ref().is_some_and(|c| h < c.min_height_m))
        .collect();
    let to_coarse = |&(x, y): &(usize, usize)| (y / factor) * cw + x / factor;
    let positive_c: Vec<usize> = positive.iter().map(to_coarse).collect();
    let negative_c: Vec<usize> = negative.iter().map(to_coarse).collect();

    let grower = Grower {
        width: cw,
        height: ch,
        colours: &colours,
        height_top: &height_top,
        is_support: &is_support,
        radius: (params.seed_radius_px / factor as f32).max(1.0),
        border: params.border_px.div_ceil(factor),
        components: params.components,
    };
    let object_growth = if cues.is_some() {
        Growth::Reach
    } else {
        Growth::ReachUnexplained
    };
    let object_side = grower.claim(&positive_c, cues.as_ref().map(|c| c.gate_m), object_growth);
    // The negative points grow like the positive ones only where depth gives them a region: without one
    // they would claim everything that is not border.
    let negative_gate = match (&cues, depth) {
        (Some(c), Some(d)) => seed_gate(&c.plane, d, width, negative, params),
        _ => None,
    };
    let other_growth = if negative_gate.is_some() {
        Growth::Unexplained
    } else {
        Growth::Samples
    };
    let other_side = grower.claim(&negative_c, negative_gate, other_growth);

    // Outside the positive points' region is background for sure; the points themselves are hard.
    let region = object_side.region;
    let mut hard: Vec<Hard> = region
        .iter()
        .map(|&r| if r { Hard::Free } else { Hard::Background })
        .collect();
    for &i in &negative_c {
        hard[i] = Hard::Background;
    }
    for &i in &positive_c {
        hard[i] = Hard::Object;
    }
    let object: Vec<bool> = (0..n)
        .map(|i| {
            hard[i] == Hard::Object
                || (hard[i] == Hard::Free && object_side.grown[i] && !other_side.grown[i])
        })
        .collect();

    // The surroundings' model: what depth or the border says is something else, and what the negative
    // points claim, with an equal say each. With neither, the support's colours.
    let mut surroundings: Vec<Vec<usize>> = vec![
        object_side.context,
        (0..n).filter(|&i| other_side.grown[i]).collect(),
    ];
    if surroundings.iter().all(|s| s.is_empty()) {
        surroundings.push((0..n).filter(|&i| is_support[i]).collect());
    }
    let grid = Grid {
        width: cw,
        height: ch,
        colour: &colours,
        steps: if coarse.has_depth() {
            Steps::Blocks {
                across: &coarse.jump_across,
                along: &coarse.jump_along,
            }
        } else {
            Steps::None
        },
        smoothness: params.smoothness,
        depth_edge_m: params.depth_edge_m,
    };
    let (object, models) = grabcut(
        &grid,
        &hard,
        object,
        &object_side.samples,
        &surroundings,
        params,
    );
    let min_part = MIN_PART_FRACTION * n as f32;
    let object = if cues.is_some() {
        keep_parts(&object, cw, ch, &positive_c, |part| {
            part.len() as f32 >= min_part
        })
    } else {
        flood(&object, cw, ch, &positive_c)
    };

    let full = refine(&Refinement {
        rgb,
        depth,
        coarse: &coarse,
        object: &object,
        cues: cues.as_ref(),
        positive,
        negative,
        models: models.as_ref(),
        params,
    });
    let seeds: Vec<usize> = positive.iter().map(|&(x, y)| y * width + x).collect();
    let min_part = MIN_PART_FRACTION * (width * height) as f32;
    let result = match (&cues, depth) {
        // A part away from the positive points is kept when it lies on top of its surroundings (a foot on
        // the quilt), not when it is flush with them (a patch of the quilt's pattern).
        (Some(_), Some(d)) => keep_parts(&full, width, height, &seeds, |part| {
            part.len() as f32 >= min_part && stands_out(part, &full, d, width, params.depth_edge_m)
        }),
        _ => flood(&full, width, height, &seeds),
    };
    result.into_iter().map(u8::from).collect()
}

/// GrabCut rounds on the free pixels of `grid`, from the labelling `object`: fit the object's mixture to
/// the object (and the positive samples) and the surroundings' to `surroundings`, cut, repeat until the
/// labelling settles. Returns the labelling and the last models.
fn grabcut(
    grid: &Grid,
    hard: &[Hard],
    mut object: Vec<bool>,
    positive_samples: &[usize],
    surroundings: &[Vec<usize>],
    params: &SegmentParams,
) -> (Vec<bool>, Option<(Gmm, Gmm)>) {
    let n = grid.width * grid.height;
    let nodes: Vec<usize> = (0..n).filter(|&i| hard[i] == Hard::Free).collect();
    let mut models = None;
    for _ in 0..params.iterations {
        let object_samples: Vec<usize> = (0..n)
            .filter(|&i| object[i])
            .chain(positive_samples.iter().copied())
            .collect();
        let (Some(fg), Some(bg)) = (
            fit(grid.colour, &object_samples, params.components),
            fit_balanced(grid.colour, surroundings, params.components),
        ) else {
            break;
        };
        let cut = grid.cut(&nodes, hard, &object, &fg, &bg);
        let settled = cut == object;
        object = cut;
        models = Some((fg, bg));
        if settled {
            break;
        }
    }
    (object, models)
}

/// The support plane and the object's height gate, when depth can be trusted for this prompt: a plane was
/// found and the positive points stand on something above it (points on the support itself make depth
/// useless here).
fn depth_cues(
    depth: &[f32],
    width: usize,
    positive: &[(usize, usize)],
    params: &SegmentParams,
) -> Option<DepthCues> {
    let height = depth.len() / width;
    let plane = find_support_plane(
        &plane_readings(width, height, depth),
        params.plane_tolerance_m,
    )?;
    let gate_m = seed_gate(&plane, depth, width, positive, params)?;
    Some(DepthCues {
        plane,
        gate_m,
        min_height_m: params.min_height_m,
    })
}

/// How high a pixel must be to join the region of `seeds`: `seed_height_fraction` of their lower-quartile
/// height, at least `min_height_m`. Points on the support are left out (a click that slipped off an
/// edge); `None` when no point is above it.
fn seed_gate(
    plane: &SupportPlane,
    depth: &[f32],
    width: usize,
    seeds: &[(usize, usize)],
    params: &SegmentParams,
) -> Option<f32> {
    let heights: Vec<f32> = seeds
        .iter()
        .filter_map(|&(x, y)| plane.height(x as f32 + 0.5, y as f32 + 0.5, depth[y * width + x]))
        .filter(|&h| h.is_finite() && h >= params.min_height_m)
        .collect();
    if heights.is_empty() {
        return None;
    }
    let seed_height = crate::claim::quantile(&heights, SEED_HEIGHT_QUANTILE);
    Some((params.seed_height_fraction * seed_height).max(params.min_height_m))
}

/// The colour space the models live in: log-chromaticity (shading under white light leaves it unchanged)
/// and log-brightness weighted by `brightness_weight`, so a surface tilted away from the light still matches
/// itself lying flat. Units: 100 per unit of log ratio, about 1 per 1 % of chroma change.
fn colour_feature(c: Colour, params: &SegmentParams) -> Feature {
    let [r, g, b] = c.map(|v| v + 4.0);
    [
        100.0 * (r / g).ln(),
        100.0 * (b / g).ln(),
        params.brightness_weight * ((r + g + b) / 3.0).ln(),
    ]
}

struct Refinement<'a> {
    rgb: &'a RgbImage,
    depth: Option<&'a [f32]>,
    coarse: &'a Coarse,
    /// The coarse result.
    object: &'a [bool],
    cues: Option<&'a DepthCues>,
    positive: &'a [(usize, usize)],
    negative: &'a [(usize, usize)],
    /// The last coarse models (object, surroundings).
    models: Option<&'a (Gmm, Gmm)>,
    params: &'a SegmentParams,
}

/// Re-cuts the boundary at full resolution: pixels within one coarse pixel of the upsampled outline are
/// free, the rest keep the coarse label. The models are refitted on full-resolution pixels of the ring just
/// beyond (box-averaged colours are smoother than the pixels themselves, and the ring is what the boundary
/// separates), falling back to the coarse ones.
fn refine(r: &Refinement) -> Vec<bool> {
    let (width, height) = (r.rgb.width as usize, r.rgb.height as usize);
    let (cw, f) = (r.coarse.width, r.coarse.factor);
    let upsampled: Vec<bool> = (0..width * height)
        .map(|k| r.object[(k / width / f) * cw + (k % width) / f])
        .collect();
    if f == 1 {
        return upsampled;
    }
    let band_px = f;
    let ring_px = 3 * f;
    let distance = distance_to_outline(&upsampled, width, height, ring_px);
    let below_gate = |k: usize| -> bool {
        match (r.cues, r.depth) {
            (Some(c), Some(d)) => c
                .plane
                .height((k % width) as f32 + 0.5, (k / width) as f32 + 0.5, d[k])
                .is_some_and(|h| h < c.gate_m),
            _ => false,
        }
    };
    // Features only where the cut or the refit looks (the band, the ring and their neighbours).
    let mut colours: Vec<Feature> = vec![[0.0; 3]; width * height];
    let mut hard = vec![Hard::Free; width * height];
    let mut nodes: Vec<usize> = Vec::new();
    let (mut fg_ring, mut bg_ring) = (Vec::new(), Vec::new());
    for k in 0..width * height {
        let d = distance[k] as usize;
        if d <= ring_px + 1 {
            let p = &r.rgb.data[3 * k..3 * k + 3];
            colours[k] = colour_feature(
                [f32::from(p[0]), f32::from(p[1]), f32::from(p[2])],
                r.params,
            );
        }
        if d <= band_px {
            if below_gate(k) {
                hard[k] = Hard::Background;
            } else {
                nodes.push(k);
            }
            continue;
        }
        hard[k] = if upsampled[k] {
            Hard::Object
        } else {
            Hard::Background
        };
        // Ring samples: every other pixel each way is plenty. Pixels below the gate are background
        // whatever their colour: they say nothing about what the boundary separates.
        if d <= ring_px && (k % width) % 2 == 0 && (k / width) % 2 == 0 {
            if upsampled[k] {
                fg_ring.push(k);
            } else if !below_gate(k) {
                bg_ring.push(k);
            }
        }
    }
    for &(x, y) in r.negative {
        hard[y * width + x] = Hard::Background;
    }
    for &(x, y) in r.positive {
        hard[y * width + x] = Hard::Object;
    }
    nodes.retain(|&k| hard[k] == Hard::Free);
    let keep_coarse = |hard: &[Hard]| -> Vec<bool> {
        (0..width * height)
            .map(|k| hard[k] == Hard::Object || (hard[k] == Hard::Free && upsampled[k]))
            .collect()
    };
    let refit = |ring: &[usize]| {
        (ring.len() >= MIN_RING_SAMPLES)
            .then(|| fit(&colours, ring, r.params.components))
            .flatten()
    };
    let fg = refit(&fg_ring).or_else(|| r.models.map(|m| m.0.clone()));
    let bg = refit(&bg_ring).or_else(|| r.models.map(|m| m.1.clone()));
    let (Some(fg), Some(bg)) = (fg, bg) else {
        return keep_coarse(&hard);
    };
    if nodes.is_empty() {
        return keep_coarse(&hard);
    }
    let grid = Grid {
        width,
        height,
        colour: &colours,
        steps: r.depth.map_or(Steps::None, Steps::Readings),
        smoothness: r.params.smoothness,
        depth_edge_m: r.params.depth_edge_m,
    };
    grid.cut(&nodes, &hard, &upsampled, &fg, &bg)
}
