//! The graph cut on an image grid: a colour term from two mixtures and a contrast- and depth-sensitive
//! Potts smoothness term between 4-neighbours, minimised exactly by max-flow.

use crate::gmm::{Feature, Gmm};
use crate::maxflow::GraphBuilder;
use crate::raster::{valid_depth, Colour};

/// Energies (nats) become integer capacities at this many units per nat.
const ENERGY_SCALE: f32 = 32.0;
/// A colour term never says more than this (nats): an outlier to both models should not dominate.
const MAX_UNARY_NATS: f32 = 30.0;

/// What a pixel is before any cut.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Hard {
    Free,
    Object,
    Background,
}

/// Depth steps between grid neighbours.
#[derive(Clone, Copy)]
pub enum Steps<'a> {
    None,
    /// Full resolution: the difference of the two readings.
    Readings(&'a [f32]),
    /// Coarse: the largest full-resolution step in either block, in the link's direction (see
    /// [`crate::raster::Coarse::jump_across`]).
    Blocks {
        across: &'a [f32],
        along: &'a [f32],
    },
}

impl Steps<'_> {
    /// Depth step between neighbours `i` and `j` (0 when unknown).
    pub fn between(&self, i: usize, j: usize) -> f32 {
        match *self {
            Steps::None => 0.0,
            Steps::Readings(d) => {
                let (a, b) = (d[i], d[j]);
                if valid_depth(a) && valid_depth(b) {
                    (a - b).abs()
                } else {
                    0.0
                }
            }
            Steps::Blocks { across, along } => {
                let steps = if i.abs_diff(j) == 1 { across } else { along };
                steps[i].max(steps[j])
            }
        }
    }
}

/// The 4-neighbours of pixel `i` on a `width`×`height` grid.
pub fn neighbours(i: usize, width: usize, height: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (i % width, i / width);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < width).then(|| i + 1),
        (y > 0).then(|| i - width),
        (y + 1 < height).then(|| i + width),
    ]
    .into_iter()
    .flatten()
}

pub fn distance2(a: Colour, b: Colour) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// One image grid the graph cut runs on.
pub struct Grid<'a> {
    pub width: usize,
    pub height: usize,
    /// Colour features: what the models and the contrast term see.
    pub colour: &'a [Feature],
    pub steps: Steps<'a>,
    /// Weight of the smoothness term (GrabCut's γ).
    pub smoothness: f32,
    /// Depth step at which the smoothness term has fallen to e^-½.
    pub depth_edge_m: f32,
}

impl Grid<'_> {
    /// GrabCut's β: the inverse of twice the mean squared colour difference between neighbouring nodes.
    fn beta(&self, nodes: &[usize], is_node: &[bool]) -> f32 {
        let (mut sum, mut count) = (0.0f64, 0u64);
        for &i in nodes {
            for j in neighbours(i, self.width, self.height) {
                if j > i && is_node[j] {
                    sum += f64::from(distance2(self.colour[i], self.colour[j]));
                    count += 1;
                }
            }
        }
        if sum > 0.0 {
            (count as f64 / (2.0 * sum)) as f32
        } else {
            0.0
        }
    }

    /// The price of a label change between neighbours: low across colour edges and depth steps.
    fn smoothness(&self, i: usize, j: usize, beta: f32) -> f32 {
        let contrast = (-beta * distance2(self.colour[i], self.colour[j])).exp();
        let s = self.steps.between(i, j) / self.depth_edge_m;
        self.smoothness * contrast * (-0.5 * s * s).exp()
    }

    /// Minimum cut over `nodes` (free pixels); every other pixel keeps its `hard` label, or its `fixed`
    /// one when it is free but not a node. Returns the object labelling of the whole grid.
    pub fn cut(
        &self,
        nodes: &[usize],
        hard: &[Hard],
        fixed: &[bool],
        fg: &Gmm,
        bg: &Gmm,
    ) -> Vec<bool> {
        let n = self.width * self.height;
        let mut index = vec![u32::MAX; n];
        for (k, &i) in nodes.iter().enumerate() {
            index[i] = k as u32;
        }
        let is_node: Vec<bool> = index.iter().map(|&k| k != u32::MAX).collect();
        let beta = self.beta(nodes, &is_node);
        let label = |i: usize| match hard[i] {
            Hard::Object => true,
            Hard::Background => false,
            Hard::Free => fixed[i],
        };
        let mut graph = GraphBuilder::with_edge_capacity(nodes.len(), 2 * nodes.len());
        for (k, &i) in nodes.iter().enumerate() {
            let c = &self.colour[i];
            let prefer_object = (bg.cost(c) - fg.cost(c)).clamp(-MAX_UNARY_NATS, MAX_UNARY_NATS);
            let t = (prefer_object * ENERGY_SCALE).round() as i64;
            graph.add_terminal(k, t.max(0), (-t).max(0));
            for j in neighbours(i, self.width, self.height) {
                let w = (self.smoothness(i, j, beta) * ENERGY_SCALE).round() as i32;
                if w <= 0 {
                    continue;
                }
                if is_node[j] {
                    if j > i {
                        graph.add_edge(k, index[j] as usize, w, w);
                    }
                } else if label(j) {
                    // A fixed neighbour: disagreeing with it is paid through the terminal.
                    graph.add_terminal(k, i64::from(w), 0);
                } else {
                    graph.add_terminal(k, 0, i64::from(w));
                }
            }
        }
        let cut = graph.solve();
        let mut out: Vec<bool> = (0..n).map(label).collect();
        for (k, &i) in nodes.iter().enumerate() {
            out[i] = cut.source_side[k];
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cut_follows_the_colour_edge_and_respects_hard_labels() {
        // 6×4: left half red, right half blue, one red pixel hard background.
        let (w, h) = (6usize, 4usize);
        let red = [100.0, 0.0, 0.0];
        let blue = [0.0, 0.0, 100.0];
        let colour: Vec<Feature> = (0..w * h)
            .map(|i| if i % w < 3 { red } else { blue })
            .collect();
        let fg = Gmm::fit(&[red; 10], 1).unwrap();
        let bg = Gmm::fit(&[blue; 10], 1).unwrap();
        let mut hard = vec![Hard::Free; w * h];
        hard[0] = Hard::Background;
        let grid = Grid {
            width: w,
            height: h,
            colour: &colour,
            steps: Steps::None,
            smoothness: 5.0,
            depth_edge_m: 0.01,
        };
        let nodes: Vec<usize> = (1..w * h).collect();
        let out = grid.cut(&nodes, &hard, &vec![false; w * h], &fg, &bg);
        for (i, &o) in out.iter().enumerate() {
            assert_eq!(o, i != 0 && i % w < 3, "pixel {i}");
        }
    }
}
