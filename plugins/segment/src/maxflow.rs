//! Boykov–Kolmogorov max-flow / min-cut ("An Experimental Comparison of Min-Cut/Max-Flow Algorithms for
//! Energy Minimization in Vision", PAMI 2004) on a sparse graph with integer capacities. Two search trees
//! grow from the terminals and are reused after each augmentation, which suits image grids: few, short
//! augmenting paths per pixel.
//!
//! Capacities are integers so every augmentation saturates an arc exactly and the search terminates.

use std::collections::VecDeque;

/// Parent marker: the node is a tree root, hanging from its terminal.
const TERMINAL: u32 = u32::MAX;
/// Parent marker: the node lost its parent during an augmentation and awaits adoption.
const ORPHAN: u32 = u32::MAX - 1;
/// Parent marker: the node belongs to neither tree.
const FREE: u32 = u32::MAX - 2;
const INFINITE_DIST: u32 = u32::MAX;

/// A graph under construction: nodes `0..n`, terminal capacities and pairwise arcs.
pub struct GraphBuilder {
    /// Terminal capacity difference per node: > 0 towards the source, < 0 towards the sink.
    terminal: Vec<i64>,
    edges: Vec<(u32, u32, i32, i32)>,
}

impl GraphBuilder {
    pub fn with_edge_capacity(nodes: usize, edges: usize) -> GraphBuilder {
        GraphBuilder {
            terminal: vec![0; nodes],
            edges: Vec::with_capacity(edges),
        }
    }

    /// Adds `source` capacity from the source and `sink` capacity to the sink of `node`. Only the difference
    /// matters for the cut (the common part is always paid), so only it is kept.
    pub fn add_terminal(&mut self, node: usize, source: i64, sink: i64) {
        self.terminal[node] += source - sink;
    }

    /// Adds an arc `a → b` of capacity `ab` and its reverse of capacity `ba` (both ≥ 0).
    pub fn add_edge(&mut self, a: usize, b: usize, ab: i32, ba: i32) {
        debug_assert!(ab >= 0 && ba >= 0 && a != b);
        self.edges.push((a as u32, b as u32, ab.max(0), ba.max(0)));
    }

    /// Computes the minimum cut; the result tells each node's side.
    pub fn solve(self) -> Cut {
        Solver::new(self).run()
    }
}

/// A minimum cut: which nodes stay on the source side.
pub struct Cut {
    pub source_side: Vec<bool>,
    /// The maximum flow (the cut's cost less what every cut pays); the tests check it.
    #[cfg_attr(not(test), allow(dead_code))]
    pub flow: i64,
}

struct Solver {
    /// CSR: the arcs leaving node `i` are `first[i]..first[i + 1]`.
    first: Vec<u32>,
    head: Vec<u32>,
    residual: Vec<i32>,
    sister: Vec<u32>,
    terminal: Vec<i64>,
    /// Arc from the node to its parent in its tree, or one of the markers.
    parent: Vec<u32>,
    in_sink_tree: Vec<bool>,
    /// Timestamp and distance-to-terminal estimates (the "distance heuristic" that keeps trees shallow).
    stamp: Vec<u32>,
    dist: Vec<u32>,
    active: VecDeque<u32>,
    is_active: Vec<bool>,
    orphans: VecDeque<u32>,
    time: u32,
    flow: i64,
}

impl Solver {
    fn new(builder: GraphBuilder) -> Solver {
        let n = builder.terminal.len();
        let mut degree = vec![0u32; n + 1];
        for &(a, b, _, _) in &builder.edges {
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        }
        let mut first = vec![0u32; n + 1];
        for i in 0..n {
            first[i + 1] = first[i] + degree[i];
        }
        let arcs = first[n] as usize;
        let mut fill = first.clone();
        let mut head = vec![0u32; arcs];
        let mut residual = vec![0i32; arcs];
        let mut sister = vec![0u32; arcs];
        for &(a, b, ab, ba) in &builder.edges {
            let i = fill[a as usize];
            fill[a as usize] += 1;
            let j = fill[b as usize];
            fill[b as usize] += 1;
            head[i as usize] = b;
            residual[i as usize] = ab;
            sister[i as usize] = j;
            head[j as usize] = a;
            residual[j as usize] = ba;
            sister[j as usize] = i;
        }
        Solver {
            first,
            head,
            residual,
            sister,
            terminal: builder.terminal,
            parent: vec![FREE; n],
            in_sink_tree: vec![false; n],
            stamp: vec![0; n],
            dist: vec![0; n],
            active: VecDeque::new(),
            is_active: vec![false; n],
            orphans: VecDeque::new(),
            time: 0,
            flow: 0,
        }
    }

    fn arcs(&self, node: u32) -> std::ops::Range<usize> {
        self.first[node as usize] as usize..self.first[node as usize + 1] as usize
    }

    fn activate(&mut self, node: u32) {
        if !self.is_active[node as usize] {
            self.is_active[node as usize] = true;
            self.active.push_back(node);
        }
    }

    fn run(mut self) -> Cut {
        for i in 0..self.terminal.len() {
            let t = self.terminal[i];
            if t != 0 {
                self.parent[i] = TERMINAL;
                self.in_sink_tree[i] = t < 0;
                self.dist[i] = 1;
                self.activate(i as u32);
            }
        }
        while let Some(node) = self.active.pop_front() {
            self.is_active[node as usize] = false;
            if self.parent[node as usize] == FREE {
                continue;
            }
            let Some(bridge) = self.grow(node) else {
                continue;
            };
            // The node may have more paths to offer: keep it at the front.
            self.is_active[node as usize] = true;
            self.active.push_front(node);
            self.time += 1;
            self.augment(bridge);
            self.adopt_orphans();
        }
        let source_side = (0..self.terminal.len())
            .map(|i| self.parent[i] != FREE && !self.in_sink_tree[i])
            .collect();
        Cut {
            source_side,
            flow: self.flow,
        }
    }

    /// Grows `node`'s tree by one layer; returns an arc from the source tree into the sink tree when the
    /// trees touch.
    fn grow(&mut self, node: u32) -> Option<u32> {
        let sink_tree = self.in_sink_tree[node as usize];
        for a in self.arcs(node) {
            // Source tree: flow leaves along `a`; sink tree: it arrives along the sister arc.
            let usable = if sink_tree {
                self.residual[self.sister[a] as usize] > 0
            } else {
                self.residual[a] > 0
            };
            if !usable {
                continue;
            }
            let j = self.head[a] as usize;
            if self.parent[j] == FREE {
                self.in_sink_tree[j] = sink_tree;
                self.parent[j] = self.sister[a];
                self.stamp[j] = self.stamp[node as usize];
                self.dist[j] = self.dist[node as usize] + 1;
                self.activate(j as u32);
            } else if self.in_sink_tree[j] != sink_tree {
                return Some(if sink_tree { self.sister[a] } else { a as u32 });
            } else if self.stamp[j] <= self.stamp[node as usize]
                && self.dist[j] > self.dist[node as usize]
            {
                // A shorter route to the terminal through `node`.
                self.parent[j] = self.sister[a];
                self.stamp[j] = self.stamp[node as usize];
                self.dist[j] = self.dist[node as usize] + 1;
            }
        }
        None
    }

    /// Pushes the bottleneck flow along source → … → bridge → … → sink and orphans saturated nodes.
    fn augment(&mut self, bridge: u32) {
        let s_start = self.head[self.sister[bridge as usize] as usize];
        let t_start = self.head[bridge as usize];
        let mut bottleneck = i64::from(self.residual[bridge as usize]);
        let mut x = s_start;
        while self.parent[x as usize] != TERMINAL {
            let up = self.parent[x as usize] as usize;
            bottleneck = bottleneck.min(i64::from(self.residual[self.sister[up] as usize]));
            x = self.head[up];
        }
        bottleneck = bottleneck.min(self.terminal[x as usize]);
        let mut x = t_start;
        while self.parent[x as usize] != TERMINAL {
            let down = self.parent[x as usize] as usize;
            bottleneck = bottleneck.min(i64::from(self.residual[down]));
            x = self.head[down];
        }
        bottleneck = bottleneck.min(-self.terminal[x as usize]);
        // Every capacity on the path is ≥ the bottleneck, which fits in i32 unless it is a terminal's.
        let f = bottleneck as i32;

        self.residual[self.sister[bridge as usize] as usize] += f;
        self.residual[bridge as usize] -= f;
        let mut x = s_start;
        while self.parent[x as usize] != TERMINAL {
            let up = self.parent[x as usize] as usize;
            let into_x = self.sister[up] as usize;
            self.residual[up] += f;
            self.residual[into_x] -= f;
            if self.residual[into_x] == 0 {
                self.make_orphan(x);
            }
            x = self.head[up];
        }
        self.terminal[x as usize] -= bottleneck;
        if self.terminal[x as usize] == 0 {
            self.make_orphan(x);
        }
        let mut x = t_start;
        while self.parent[x as usize] != TERMINAL {
            let down = self.parent[x as usize] as usize;
            self.residual[self.sister[down] as usize] += f;
            self.residual[down] -= f;
            if self.residual[down] == 0 {
                self.make_orphan(x);
            }
            x = self.head[down];
        }
        self.terminal[x as usize] += bottleneck;
        if self.terminal[x as usize] == 0 {
            self.make_orphan(x);
        }
        self.flow += bottleneck;
    }

    fn make_orphan(&mut self, node: u32) {
        self.parent[node as usize] = ORPHAN;
        self.orphans.push_back(node);
    }

    /// Finds each orphan a new parent in its own tree that still reaches the terminal, or frees it.
    fn adopt_orphans(&mut self) {
        while let Some(x) = self.orphans.pop_front() {
            let sink_tree = self.in_sink_tree[x as usize];
            let mut best_arc = FREE;
            let mut best_dist = INFINITE_DIST;
            for a in self.arcs(x) {
                let usable = if sink_tree {
                    self.residual[a] > 0
                } else {
                    self.residual[self.sister[a] as usize] > 0
                };
                let j = self.head[a];
                if !usable
                    || self.parent[j as usize] == FREE
                    || self.in_sink_tree[j as usize] != sink_tree
                {
                    continue;
                }
                if let Some(d) = self.origin_distance(j) {
                    if d < best_dist {
                        best_arc = a as u32;
                        best_dist = d;
                    }
                    // Stamp the path so later walks stop early.
                    let mut y = j;
                    let mut dd = d;
                    while self.stamp[y as usize] != self.time {
                        self.stamp[y as usize] = self.time;
                        self.dist[y as usize] = dd;
                        dd -= 1;
                        y = self.head[self.parent[y as usize] as usize];
                    }
                }
            }
            if best_arc != FREE {
                self.parent[x as usize] = best_arc;
                self.stamp[x as usize] = self.time;
                self.dist[x as usize] = best_dist + 1;
                continue;
            }
            // No way back to the terminal: free the node; its children become orphans and its neighbours
            // that could reach it become active again.
            for a in self.arcs(x) {
                let j = self.head[a];
                let pj = self.parent[j as usize];
                if pj == FREE || self.in_sink_tree[j as usize] != sink_tree {
                    continue;
                }
                let could_feed = if sink_tree {
                    self.residual[a] > 0
                } else {
                    self.residual[self.sister[a] as usize] > 0
                };
                if could_feed {
                    self.activate(j);
                }
                if pj != TERMINAL && pj != ORPHAN && self.head[pj as usize] == x {
                    self.make_orphan(j);
                }
            }
            self.parent[x as usize] = FREE;
        }
    }

    /// Distance from `node` to its terminal along parent arcs, or `None` when the chain ends at an orphan.
    fn origin_distance(&mut self, node: u32) -> Option<u32> {
        let mut d = 0u32;
        let mut y = node;
        loop {
            if self.stamp[y as usize] == self.time {
                return Some(d + self.dist[y as usize]);
            }
            let p = self.parent[y as usize];
            d += 1;
            if p == TERMINAL {
                self.stamp[y as usize] = self.time;
                self.dist[y as usize] = 1;
                return Some(d);
            }
            if p == ORPHAN {
                return None;
            }
            y = self.head[p as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator for random graphs.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 33
        }
    }

    /// The cut's cost recomputed from the labelling: it must equal the flow (max-flow = min-cut).
    fn cut_cost(terminal: &[(i64, i64)], edges: &[(usize, usize, i32, i32)], side: &[bool]) -> i64 {
        let mut cost = 0;
        for (i, &(s, t)) in terminal.iter().enumerate() {
            cost += if side[i] { t } else { s };
        }
        for &(a, b, ab, ba) in edges {
            if side[a] && !side[b] {
                cost += i64::from(ab);
            }
            if side[b] && !side[a] {
                cost += i64::from(ba);
            }
        }
        cost
    }

    #[test]
    fn random_graphs_match_brute_force_minimum_cuts() {
        let mut rng = Lcg(7);
        for _ in 0..300 {
            let n = 1 + (rng.next() % 9) as usize;
            let terminal: Vec<(i64, i64)> = (0..n)
                .map(|_| ((rng.next() % 20) as i64, (rng.next() % 20) as i64))
                .collect();
            let mut edges = Vec::new();
            for _ in 0..rng.next() % 20 {
                let a = (rng.next() % n as u64) as usize;
                let b = (rng.next() % n as u64) as usize;
                if a != b {
                    edges.push((a, b, (rng.next() % 15) as i32, (rng.next() % 15) as i32));
                }
            }
            let mut g = GraphBuilder::with_edge_capacity(n, 0);
            for (i, &(s, t)) in terminal.iter().enumerate() {
                g.add_terminal(i, s, t);
            }
            for &(a, b, ab, ba) in &edges {
                g.add_edge(a, b, ab, ba);
            }
            let cut = g.solve();
            let best = (0..1u32 << n)
                .map(|bits| {
                    let side: Vec<bool> = (0..n).map(|i| bits >> i & 1 == 1).collect();
                    cut_cost(&terminal, &edges, &side)
                })
                .min()
                .unwrap();
            // The flow counts only the terminal differences; add back what every cut pays.
            let common: i64 = terminal.iter().map(|&(s, t)| s.min(t)).sum();
            assert_eq!(cut.flow + common, best);
            assert_eq!(cut_cost(&terminal, &edges, &cut.source_side), best);
        }
    }

    /// Reference max-flow (Edmonds–Karp on a dense matrix) for graphs too large to enumerate.
    fn edmonds_karp(n: usize, terminal: &[(i64, i64)], edges: &[(usize, usize, i32, i32)]) -> i64 {
        let (s, t) = (n, n + 1);
        let m = n + 2;
        let mut cap = vec![vec![0i64; m]; m];
        for (i, &(a, b)) in terminal.iter().enumerate() {
            cap[s][i] += a;
            cap[i][t] += b;
        }
        for &(a, b, ab, ba) in edges {
            cap[a][b] += i64::from(ab);
            cap[b][a] += i64::from(ba);
        }
        let mut flow = 0;
        loop {
            let mut prev = vec![usize::MAX; m];
            prev[s] = s;
            let mut queue = std::collections::VecDeque::from([s]);
            while let Some(u) = queue.pop_front() {
                for v in 0..m {
                    if prev[v] == usize::MAX && cap[u][v] > 0 {
                        prev[v] = u;
                        queue.push_back(v);
                    }
                }
            }
            if prev[t] == usize::MAX {
                return flow;
            }
            let mut f = i64::MAX;
            let mut v = t;
            while v != s {
                f = f.min(cap[prev[v]][v]);
                v = prev[v];
            }
            let mut v = t;
            while v != s {
                cap[prev[v]][v] -= f;
                cap[v][prev[v]] += f;
                v = prev[v];
            }
            flow += f;
        }
    }

    #[test]
    fn random_grids_match_a_reference_max_flow() {
        let mut rng = Lcg(11);
        for round in 0..40 {
            let (w, h) = (3 + round % 9, 2 + round % 7);
            let n = w * h;
            let terminal: Vec<(i64, i64)> = (0..n)
                .map(|_| match rng.next() % 4 {
                    0 => ((rng.next() % 100) as i64, 0),
                    1 => (0, (rng.next() % 100) as i64),
                    2 => (1 << 30, 0),
                    _ => (0, 0),
                })
                .collect();
            let mut edges = Vec::new();
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    if x + 1 < w {
                        let c = (rng.next() % 40) as i32;
                        edges.push((i, i + 1, c, c));
                    }
                    if y + 1 < h {
                        let c = (rng.next() % 40) as i32;
                        edges.push((i, i + w, c, (rng.next() % 40) as i32));
                    }
                }
            }
            let mut g = GraphBuilder::with_edge_capacity(n, 0);
            for (i, &(s, t)) in terminal.iter().enumerate() {
                g.add_terminal(i, s, t);
            }
            for &(a, b, ab, ba) in &edges {
                g.add_edge(a, b, ab, ba);
            }
            let cut = g.solve();
            let reference = edmonds_karp(n, &terminal, &edges);
            assert_eq!(cut.flow, reference, "round {round}");
            assert_eq!(cut_cost(&terminal, &edges, &cut.source_side), reference);
        }
    }

    #[test]
    fn a_grid_splits_along_its_weakest_column() {
        // 3×4 grid, left column tied to the source, right to the sink; the link between columns 1 and 2 is
        // the cheapest, so the cut runs there.
        let (w, h) = (4usize, 3usize);
        let mut g = GraphBuilder::with_edge_capacity(w * h, 0);
        for y in 0..h {
            g.add_terminal(y * w, 1000, 0);
            g.add_terminal(y * w + w - 1, 0, 1000);
            for x in 0..w - 1 {
                let c = if x == 1 { 1 } else { 10 };
                g.add_edge(y * w + x, y * w + x + 1, c, c);
            }
        }
        let cut = g.solve();
        assert_eq!(cut.flow, 3);
        for y in 0..h {
            assert_eq!(
                &cut.source_side[y * w..y * w + w],
                &[true, true, false, false]
            );
        }
    }
}
