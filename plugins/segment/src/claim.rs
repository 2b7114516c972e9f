//! What each side of a prompt claims before any cut, on the coarse grid: the region its points stand on,
//! the surroundings that region is seen against, and the pixels it takes for its colour model.

use crate::gmm::{Feature, Gmm};
use crate::grid::{distance2, neighbours};
use crate::raster::flood;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Colour samples a mixture is fitted to at most (a fixed stride over the candidates).
pub const MAX_SAMPLES: usize = 5000;
/// Fewer surroundings pixels than this and there is nothing to model: the region is all there is.
const MIN_CONTEXT: usize = 30;
/// The other side claims the region's pixels its surroundings explain worse than this share of their
/// own pixels.
const OUTLIER_QUANTILE: f32 = 0.95;
/// Each geodesic step costs at least this much (colour-feature units), so flat areas still have extent.
const GEODESIC_STEP: f32 = 1.0;

pub struct Claim {
    /// Pixels connected to the points over high-enough pixels (everything without a height gate).
    pub region: Vec<bool>,
    /// Surroundings: raised pixels outside the region, or the image border without depth.
    pub context: Vec<usize>,
    /// Pixels around the points (inside the region).
    pub samples: Vec<usize>,
    /// What the side takes for its colour model.
    pub grown: Vec<bool>,
}

/// How a side grows into its region.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Growth {
    /// The object's side: the pixels its points reach (geodesically, over colour differences) before the
    /// surroundings do. A patch of some colour the surroundings lack, but cut off from the points by the
    /// surroundings' own pattern, stays out: it is more likely an unseen part of the surroundings.
    Reach,
    /// The other side: whatever its points reach through pixels its surroundings cannot explain. It only
    /// has to keep the object's model clean of its colours, so it errs on the side of claiming more.
    Unexplained,
    /// Both: what the points reach first and the surroundings cannot explain. Without depth the region is
    /// the whole image and the surroundings only the far-away border, so the points reach the plain sheet
    /// around a head before the border does; the colour test keeps the sheet out.
    ReachUnexplained,
    /// Just the pixels around the points.
    Samples,
}

/// The coarse grid claims are grown on.
pub struct Grower<'a> {
    pub width: usize,
    pub height: usize,
    pub colours: &'a [Feature],
    /// Height of each pixel's highest reading above the support, NaN where unknown.
    pub height_top: &'a [f32],
    pub is_support: &'a [bool],
    /// Sample disc radius and border band width, coarse pixels.
    pub radius: f32,
    pub border: usize,
    pub components: usize,
}

impl Grower<'_> {
    /// The claim of the points `seeds`: with a height `gate` its region is what they reach over pixels at
    /// least that high and its surroundings are the raised pixels outside; without one the region is the
    /// whole image and the surroundings are the border band (when `border` is on).
    pub fn claim(&self, seeds: &[usize], gate: Option<f32>, growth: Growth) -> Claim {
        let n = self.width * self.height;
        let region = match gate {
            Some(g) => {
                // Unknown heights (NaN) do not block the region.
                let allowed: Vec<bool> = self
                    .height_top
                    .iter()
                    .map(|&h| h.is_nan() || h >= g)
                    .collect();
                flood(&allowed, self.width, self.height, seeds)
            }
            None => vec![true; n],
        };
        let samples: Vec<usize> = disc(seeds, self.radius, self.width, self.height)
            .into_iter()
            .filter(|&i| region[i] && !self.is_support[i])
            .collect();
        let mut context: Vec<usize> = Vec::new();
        if gate.is_some() {
            context.extend((0..n).filter(|&i| !region[i] && !self.is_support[i]));
        } else if self.border > 0 {
            let mut near_seed = vec![false; n];
            for i in disc(seeds, 2.0 * self.radius, self.width, self.height) {
                near_seed[i] = true;
            }
            let (w, h, b) = (self.width, self.height, self.border);
            context.extend((0..n).filter(|&i| {
                let (x, y) = (i % w, i / w);
                (x < b || y < b || x + b >= w || y + b >= h) && !near_seed[i]
            }));
        }
        if context.len() < MIN_CONTEXT {
            context.clear();
        }
        let reach = matches!(growth, Growth::Reach | Growth::ReachUnexplained);
        let unexplained = matches!(growth, Growth::Unexplained | Growth::ReachUnexplained);
        let mut grown = match growth {
            Growth::Samples => vec![false; n],
            _ => region.clone(),
        };
        if reach && !context.is_empty() {
            let from_seeds = self.geodesic(&samples, &region);
            let from_context = self.geodesic(&context, &region);
            for i in 0..n {
                grown[i] &= from_seeds[i] < from_context[i];
            }
        }
        if unexplained {
            if let Some(model) = fit(self.colours, &context, self.components) {
                let own: Vec<f32> = subsample(&context)
                    .iter()
                    .map(|&i| model.cost(&self.colours[i]))
                    .collect();
                let threshold = quantile(&own, OUTLIER_QUANTILE);
                for (g, c) in grown.iter_mut().zip(self.colours) {
                    *g &= model.cost(c) > threshold;
                }
            }
            for &i in &samples {
                grown[i] = true;
            }
            grown = flood(&grown, self.width, self.height, seeds);
        }
        for &i in &samples {
            grown[i] = true;
        }
        Claim {
            region,
            context,
            samples,
            grown,
        }
    }

    /// Geodesic distance from `sources` over `within` pixels (sources may lie outside it): the cheapest
    /// path, each 4-neighbour step costing its colour difference plus `GEODESIC_STEP`.
    fn geodesic(&self, sources: &[usize], within: &[bool]) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        let mut dist = vec![f32::INFINITY; w * h];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            dist[s] = 0.0;
            heap.push((Reverse(0u32), s));
        }
        // Non-negative floats order like their bit patterns, so the heap can key on those.
        while let Some((Reverse(key), i)) = heap.pop() {
            let d = f32::from_bits(key);
            if d > dist[i] {
                continue;
            }
            for j in neighbours(i, w, h) {
                if !within[j] {
                    continue;
                }
                let next = d + GEODESIC_STEP + distance2(self.colours[i], self.colours[j]).sqrt();
                if next < dist[j] {
                    dist[j] = next;
                    heap.push((Reverse(next.to_bits()), j));
                }
            }
        }
        dist
    }
}

/// The `q` quantile of `values` (nearest rank); 0 for none.
pub fn quantile(values: &[f32], q: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q).round() as usize]
}

/// At most `MAX_SAMPLES` of `indices`, evenly strided.
pub fn subsample(indices: &[usize]) -> Vec<usize> {
    let stride = indices.len().div_ceil(MAX_SAMPLES).max(1);
    indices.iter().step_by(stride).copied().collect()
}

/// A mixture fitted to the features at `indices` (subsampled).
pub fn fit(features: &[Feature], indices: &[usize], k: usize) -> Option<Gmm> {
    let samples: Vec<Feature> = subsample(indices).iter().map(|&i| features[i]).collect();
    Gmm::fit(&samples, k)
}

/// One mixture fitted to several sample sets, each subsampled or repeated (at most 8-fold) to an equal
/// share, so a big set does not drown a small one.
pub fn fit_balanced(features: &[Feature], groups: &[Vec<usize>], k: usize) -> Option<Gmm> {
    const MAX_REPEAT: usize = 8;
    let used: Vec<&Vec<usize>> = groups.iter().filter(|g| !g.is_empty()).collect();
    if used.is_empty() {
        return None;
    }
    let share = MAX_SAMPLES / used.len();
    let mut samples: Vec<Feature> = Vec::with_capacity(MAX_SAMPLES);
    for group in used {
        let stride = group.len().div_ceil(share).max(1);
        let picked: Vec<Feature> = group.iter().step_by(stride).map(|&i| features[i]).collect();
        for _ in 0..(share / picked.len()).clamp(1, MAX_REPEAT) {
            samples.extend(&picked);
        }
    }
    Gmm::fit(&samples, k)
}

/// Pixels within `radius` of any of `centres` on a `width`×`height` grid, each once.
pub fn disc(centres: &[usize], radius: f32, width: usize, height: usize) -> Vec<usize> {
    let mut seen = vec![false; width * height];
    let r = radius.ceil() as isize;
    let mut out = Vec::new();
    for &c in centres {
        let (cx, cy) = ((c % width) as isize, (c / width) as isize);
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (cx + dx, cy + dy);
                if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
                    continue;
                }
                if ((dx * dx + dy * dy) as f32) > radius * radius {
                    continue;
                }
                let i = y as usize * width + x as usize;
                if !seen[i] {
                    seen[i] = true;
                    out.push(i);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_object_side_stops_where_the_surroundings_get_first() {
        // 40×3: a raised region x < 30 against raised context x ≥ 30 (lower than the gate). The region is
        // blue up to x = 10, then red like the context: the red part is the context's to reach.
        let (w, h) = (40usize, 3usize);
        let blue = [0.0, 0.0, 100.0];
        let red = [100.0, 0.0, 0.0];
        let colours: Vec<Feature> = (0..w * h)
            .map(|i| if i % w < 10 { blue } else { red })
            .collect();
        let height_top: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 30 { 0.05 } else { 0.005 })
            .collect();
        let grower = Grower {
            width: w,
            height: h,
            colours: &colours,
            height_top: &height_top,
            is_support: &vec![false; w * h],
            radius: 1.0,
            border: 0,
            components: 2,
        };
        let claim = grower.claim(&[w], Some(0.01), Growth::Reach);
        assert_eq!(claim.context.len(), 30);
        for i in 0..w * h {
            assert_eq!(claim.region[i], i % w < 30);
            assert_eq!(claim.grown[i], i % w < 10, "pixel {i}");
        }
        // Claiming what the context cannot explain takes the blue part too, and nothing red.
        let claim = grower.claim(&[w], Some(0.01), Growth::Unexplained);
        for i in 0..w * h {
            assert_eq!(claim.grown[i], i % w < 10, "pixel {i}");
        }
    }

    #[test]
    fn the_object_side_reaches_what_its_points_get_to_first() {
        // A row: seed | plain blue strip | red edge | flat context. The strip is reached from the seed
        // across no edge; the context must cross the red edge.
        let blue = [0.0, 0.0, 100.0];
        let red = [100.0, 0.0, 0.0];
        let colours: Vec<Feature> = (0..10).map(|x| if x == 6 { red } else { blue }).collect();
        let height_top: Vec<f32> = (0..10).map(|x| if x < 7 { 0.05 } else { 0.005 }).collect();
        let grower = Grower {
            width: 10,
            height: 1,
            colours: &colours,
            height_top: &height_top,
            is_support: &[false; 10],
            radius: 0.5,
            border: 0,
            components: 2,
        };
        // Too little context to model: the whole region.
        let claim = grower.claim(&[0], Some(0.01), Growth::Reach);
        assert_eq!(claim.region, (0..10).map(|x| x < 7).collect::<Vec<_>>());
        assert!(claim.grown[..7].iter().all(|&g| g));
        assert!(quantile(&[3.0, 1.0, 2.0], 0.5) == 2.0 && quantile(&[], 0.5) == 0.0);
        assert_eq!(disc(&[0], 1.0, 3, 3).len(), 3);
    }
}
