//! Connected parts of a mask: which to keep, whether a part lies on top of its surroundings, and distances
//! to a mask's outline.

use crate::grid::neighbours;
use crate::raster::valid_depth;

/// Keeps the 4-connected parts of `mask` that hold a seed, and those without one that `keep_unseeded`
/// accepts (given their pixels).
pub fn keep_parts(
    mask: &[bool],
    width: usize,
    height: usize,
    seeds: &[usize],
    keep_unseeded: impl Fn(&[usize]) -> bool,
) -> Vec<bool> {
    let n = width * height;
    let mut visited = vec![false; n];
    let mut keep = vec![false; n];
    let mut is_seed = vec![false; n];
    for &s in seeds {
        is_seed[s] = true;
    }
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for start in 0..n {
        if !mask[start] || visited[start] {
            continue;
        }
        members.clear();
        let mut seeded = false;
        visited[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            members.push(i);
            seeded |= is_seed[i];
            for j in neighbours(i, width, height) {
                if mask[j] && !visited[j] {
                    visited[j] = true;
                    stack.push(j);
                }
            }
        }
        if seeded || keep_unseeded(&members) {
            for &i in &members {
                keep[i] = true;
            }
        }
    }
    keep
}

/// Whether a part lies on top of its surroundings: at least half its outline is a depth step of more
/// than `step_m` down to the outside (a hand lying on the quilt), not a flush edge (a patch of pattern).
/// The step is looked for a few pixels either side of the outline, so an outline a pixel off still finds
/// it.
pub fn stands_out(
    members: &[usize],
    mask: &[bool],
    depth: &[f32],
    width: usize,
    step_m: f32,
) -> bool {
    let height = mask.len() / width;
    let (mut outline, mut steps) = (0usize, 0usize);
    for &i in members {
        let (x, y) = ((i % width) as isize, (i / width) as isize);
        for (dx, dy) in [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)] {
            let at = |k: isize| -> Option<usize> {
                let (px, py) = (x + dx * k, y + dy * k);
                (px >= 0 && py >= 0 && (px as usize) < width && (py as usize) < height)
                    .then(|| py as usize * width + px as usize)
            };
            let Some(out) = at(1) else { continue };
            if mask[out] {
                continue;
            }
            outline += 1;
            let readings = |ks: [isize; 3]| ks.into_iter().filter_map(at).map(|k| depth[k]);
            let nearest_inside = readings([0, -1, -2])
                .filter(|&z| valid_depth(z))
                .fold(f32::INFINITY, f32::min);
            let farthest_outside = readings([1, 2, 3])
                .filter(|&z| valid_depth(z))
                .fold(f32::NEG_INFINITY, f32::max);
            if farthest_outside - nearest_inside > step_m {
                steps += 1;
            }
        }
    }
    outline > 0 && steps * 2 >= outline
}

/// Steps (4-connected) from each pixel to the nearest pixel with a differently labelled 4-neighbour, up
/// to `cap`; `u8::MAX` beyond it (everywhere when the mask has no outline).
pub fn distance_to_outline(mask: &[bool], width: usize, height: usize, cap: usize) -> Vec<u8> {
    let cap = cap.min(u8::MAX as usize - 1) as u8;
    let mut distance = vec![u8::MAX; mask.len()];
    let mut frontier: Vec<usize> = Vec::new();
    for i in 0..mask.len() {
        if neighbours(i, width, height).any(|j| mask[j] != mask[i]) {
            distance[i] = 0;
            frontier.push(i);
        }
    }
    let mut next = Vec::new();
    for d in 1..=cap {
        for &i in &frontier {
            for j in neighbours(i, width, height) {
                if distance[j] == u8::MAX {
                    distance[j] = d;
                    next.push(j);
                }
            }
        }
        std::mem::swap(&mut frontier, &mut next);
        next.clear();
    }
    distance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unseeded_parts_are_kept_only_when_accepted() {
        // Two parts on a 5×1 row: [0, 1] holds the seed, [3, 4] does not.
        let mask = [true, true, false, true, true];
        assert_eq!(
            keep_parts(&mask, 5, 1, &[0], |_| false),
            vec![true, true, false, false, false]
        );
        assert_eq!(
            keep_parts(&mask, 5, 1, &[0], |part| part.len() >= 2),
            mask.to_vec()
        );
    }

    #[test]
    fn a_raised_block_stands_out_and_a_flush_one_does_not() {
        // 8×8 floor at 1.0 m with a 2×2 block in the middle.
        let (w, h) = (8usize, 8usize);
        let mut mask = vec![false; w * h];
        let members: Vec<usize> = [27, 28, 35, 36].to_vec();
        for &i in &members {
            mask[i] = true;
        }
        let mut depth = vec![1.0f32; w * h];
        assert!(!stands_out(&members, &mask, &depth, w, 0.01));
        for &i in &members {
            depth[i] = 0.97;
        }
        assert!(stands_out(&members, &mask, &depth, w, 0.01));
        assert_eq!(h, mask.len() / w);
    }

    #[test]
    fn distances_grow_away_from_the_outline() {
        let mask = [false, false, true, true, true, true];
        assert_eq!(
            distance_to_outline(&mask, 6, 1, 2),
            vec![1, 0, 0, 1, 2, u8::MAX]
        );
    }
}
