//! Parts of the infant seen apart from the body and ringed by the quilt: a forearm or shin lying on the
//! cloth, whose thigh or upper arm runs under it. The camera sees it on top of the quilt whatever the pose
//! model says, so it is a limb on the quilt; [`nearest_limb`] says whose.

use crate::hull::Point;
use tuck_api::Mask;

/// Fewer pixels than this and a part is segmentation noise, not a limb (a hand on the quilt is about 200).
const MIN_PIXELS: usize = 40;
/// At least this share of the pixels bordering the part (outside the infant mask) must be quilt: ringed by
/// the cloth, not lying beside it.
const MIN_QUILT_BORDER: f64 = 0.75;

/// One part of the infant mask apart from the body: its pixels (row-major indices into the mask).
#[derive(Clone, Debug, PartialEq)]
pub struct Island {
    pub pixels: Vec<usize>,
    pub width: u32,
}

impl Island {
    pub fn point(&self, i: usize) -> Point {
        let w = self.width as usize;
        [(i % w) as f64 + 0.5, (i / w) as f64 + 0.5]
    }

    /// Sets its pixels in `mask` (one the size of the infant mask it came from).
    pub fn paint(&self, mask: &mut Mask) {
        for &i in &self.pixels {
            if let Some(m) = mask.data.get_mut(i) {
                *m = 1;
            }
        }
    }

    /// A few of its pixels, spread over it (prompts and the primitives' limb points).
    pub fn samples(&self, n: usize) -> Vec<Point> {
        let step = (self.pixels.len() / n.max(1)).max(1);
        self.pixels
            .iter()
            .step_by(step)
            .map(|&i| self.point(i))
            .collect()
    }
}

/// The parts of `infant` (8-connected) other than its largest and any holding one of `anchors` (the face
/// keypoints: the head belongs to the body), at least [`MIN_PIXELS`] large, whose border is mostly quilt.
pub fn islands_on_quilt(infant: &Mask, quilt: &Mask, anchors: &[Point]) -> Vec<Island> {
    let (w, h) = (infant.width as usize, infant.height as usize);
    if quilt.width != infant.width || quilt.height != infant.height || w == 0 || h == 0 {
        return Vec::new();
    }
    let mut label = vec![usize::MAX; w * h];
    let mut parts: Vec<Vec<usize>> = Vec::new();
    for start in 0..w * h {
        if infant.data[start] == 0 || label[start] != usize::MAX {
            continue;
        }
        let id = parts.len();
        let mut part = vec![start];
        label[start] = id;
        let mut k = 0;
        while k < part.len() {
            let i = part[k];
            k += 1;
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for (dx, dy) in NEIGHBOURS_8 {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let j = ny as usize * w + nx as usize;
                if infant.data[j] != 0 && label[j] == usize::MAX {
                    label[j] = id;
                    part.push(j);
                }
            }
        }
        parts.push(part);
    }
    let largest = (0..parts.len()).max_by_key(|&p| parts[p].len());
    let anchored: Vec<usize> = anchors
        .iter()
        .filter(|a| a[0] >= 0.0 && a[1] >= 0.0 && a[0] < w as f64 && a[1] < h as f64)
        .map(|a| label[a[1] as usize * w + a[0] as usize])
        .collect();
    parts
        .into_iter()
        .enumerate()
        .filter(|(id, part)| {
            Some(*id) != largest && !anchored.contains(id) && part.len() >= MIN_PIXELS
        })
        .filter(|(_, part)| quilt_border_share(part, infant, quilt) >= MIN_QUILT_BORDER)
        .map(|(_, pixels)| Island {
            pixels,
            width: infant.width,
        })
        .collect()
}

const NEIGHBOURS_8: [(i64, i64); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

/// Of the pixels 4-adjacent to `part` and outside the infant mask (the image's edge counting as not quilt),
/// the share that is quilt.
fn quilt_border_share(part: &[usize], infant: &Mask, quilt: &Mask) -> f64 {
    let (w, h) = (infant.width as i64, infant.height as i64);
    let (mut on_quilt, mut border) = (0usize, 0usize);
    for &i in part {
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                border += 1;
                continue;
            }
            let j = (ny * w + nx) as usize;
            if infant.data[j] == 0 {
                border += 1;
                on_quilt += usize::from(quilt.data[j] != 0);
            }
        }
    }
    if border == 0 {
        0.0
    } else {
        on_quilt as f64 / border as f64
    }
}

/// The index of the point set (one per limb) nearest to `island`, when within `max_px` of it.
pub fn nearest_limb(island: &Island, limbs: &[Vec<Point>], max_px: f64) -> Option<usize> {
    let near = |points: &[Point]| {
        island
            .pixels
            .iter()
            .step_by(2)
            .map(|&i| island.point(i))
            .flat_map(|q| {
                points
                    .iter()
                    .map(move |p| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
            })
            .fold(f64::INFINITY, f64::min)
    };
    limbs
        .iter()
        .enumerate()
        .map(|(k, points)| (k, near(points)))
        .filter(|(_, d)| *d <= max_px)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(w: u32, h: u32, f: impl Fn(u32, u32) -> bool) -> Mask {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| u8::from(f(x, y)))
            .collect();
        Mask {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn a_part_ringed_by_quilt_apart_from_the_body_is_an_island_and_goes_to_the_nearest_limb() {
        // The body at the top, a shin on the quilt below it, a hand beside the quilt on the bare bed.
        let body = |x: u32, y: u32| (30..70).contains(&x) && y < 40;
        let shin = |x: u32, y: u32| (40..46).contains(&x) && (60..80).contains(&y);
        let hand = |x: u32, y: u32| (2..10).contains(&x) && (60..70).contains(&y);
        let infant = mask(100, 100, |x, y| body(x, y) || shin(x, y) || hand(x, y));
        let quilt = mask(100, 100, |x, y| {
            (20..90).contains(&x) && (45..95).contains(&y) && !shin(x, y)
        });
        let islands = islands_on_quilt(&infant, &quilt, &[[50.0, 10.0]]);
        assert_eq!(
            islands.len(),
            1,
            "only the shin: the body is the largest part, the hand is on the bed"
        );
        assert_eq!(islands[0].pixels.len(), 6 * 20);
        let legs = vec![
            vec![[80.0, 60.0], [80.0, 90.0]], // the other leg, far
            vec![[44.0, 50.0], [45.0, 90.0]], // a knee and an ankle guessed on either side of the shin
        ];
        assert_eq!(nearest_limb(&islands[0], &legs, 20.0), Some(1));
        assert_eq!(nearest_limb(&islands[0], &legs[..1], 20.0), None, "too far");
        let mut m = mask(100, 100, |_, _| false);
        islands[0].paint(&mut m);
        assert_eq!(m.data.iter().filter(|&&v| v == 1).count(), 120);
        assert!(
            m.data.iter().zip(&infant.data).all(|(a, b)| a <= b),
            "only the shin's pixels"
        );
        assert!(!islands[0].samples(4).is_empty());
    }

    #[test]
    fn a_part_holding_a_face_point_or_too_small_is_not_an_island() {
        let head = |x: u32, y: u32| (40..50).contains(&x) && (60..70).contains(&y);
        let body = |x: u32, _: u32| x < 20;
        let speck = |x: u32, y: u32| (70..73).contains(&x) && (70..73).contains(&y);
        let infant = mask(100, 100, |x, y| head(x, y) || body(x, y) || speck(x, y));
        let quilt = mask(100, 100, |x, y| x >= 30 && !head(x, y) && !speck(x, y));
        assert!(islands_on_quilt(&infant, &quilt, &[[45.0, 65.0]]).is_empty());
        assert_eq!(
            islands_on_quilt(&infant, &quilt, &[]).len(),
            1,
            "the head, unanchored"
        );
    }
}
