//! The landmark graph (paper §5.3–5.4): a dense weight matrix over the landmarks, the τ clip
//! that keeps only edges the local distance estimate can be trusted for, and all-pairs shortest
//! paths over what is kept.
//!
//! Matrices are faer `Mat`s indexed `(source, destination)`: `w[(i, j)]` is the estimated
//! distance from landmark `i` to landmark `j`, `+∞` meaning "no edge". faer stores columns
//! contiguously, so every hot loop here runs down a column (over sources, for one
//! destination); the textbook row update `D[i][·] ← min(D[i][·], D[i][k] + D[k][·])` is the
//! same computation with the roles of rows and columns exchanged.
use faer::Mat;
use rayon::prelude::*;

use crate::error::{Error, Result};
pub use crate::floyd_warshall::NO_HOP;
use crate::floyd_warshall::{columns_mut, floyd_warshall};

/// Below this many nodes the work per `k` is too small to be worth splitting across threads.
const PARALLEL_MIN_NODES: usize = 128;

/// Elements one rayon task should cover at least, so task overhead stays small.
const PARALLEL_MIN_WORK: usize = 32 * 1024;

/// A square matrix of edge weights: entries `≥ 0` or `+∞` (no edge), zero diagonal, no NaN.
/// The constructors establish this, so the shortest-path code can rely on it.
#[derive(Clone, Debug)]
pub struct Weights {
    w: Mat<f32>,
}

impl Weights {
    /// Weights `f(i, j)` for the edge `i → j` of `n` nodes; see [`Weights::from_mat`].
    pub fn from_fn(n: usize, f: impl FnMut(usize, usize) -> f32) -> Result<Self> {
        Self::from_mat(Mat::from_fn(n, n, f))
    }

    /// Weights from `n × n` distances in row-major order (`distances[i * n + j]` is `i → j`);
    /// see [`Weights::from_mat`].
    pub fn from_row_major(n: usize, distances: &[f32]) -> Result<Self> {
        if distances.len() != n * n {
            return Err(Error::input(format!(
                "{} distances do not form a {n} × {n} matrix",
                distances.len()
            )));
        }
        Self::from_fn(n, |i, j| distances[i * n + j])
    }

    /// Weights from a square matrix. The diagonal is set to 0 (staying put is free) and
    /// negative entries are raised to 0: a distance estimate below zero is network error, and
    /// the authors clamp it the same way. Fails with [`Error::Input`] on a non-square matrix
    /// and [`Error::NonFinite`] on NaN (`+∞` is fine: no edge).
    pub fn from_mat(mut w: Mat<f32>) -> Result<Self> {
        let n = w.nrows();
        if w.ncols() != n {
            return Err(Error::input(format!("a weight matrix must be square, not {n} × {}", w.ncols())));
        }
        for j in 0..n {
            for (i, x) in w.col_as_slice_mut(j).iter_mut().enumerate() {
                if x.is_nan() {
                    return Err(Error::NonFinite(format!("NaN weight on the edge {i} → {j}")));
                }
                if i == j || *x < 0.0 {
                    *x = 0.0;
                }
            }
        }
        Ok(Weights { w })
    }

    /// The number of nodes.
    pub fn n(&self) -> usize {
        self.w.nrows()
    }

    /// The weight of the edge `src → dst` (`+∞` when there is none).
    pub fn get(&self, src: usize, dst: usize) -> f32 {
        self.w[(src, dst)]
    }

    /// The matrix itself, `(source, destination)`.
    pub fn as_mat(&self) -> &Mat<f32> {
        &self.w
    }

    /// Whether `src → dst` is an edge: finite and not a self-loop.
    pub fn is_edge(&self, src: usize, dst: usize) -> bool {
        src != dst && self.w[(src, dst)].is_finite()
    }

    /// The number of edges (finite off-diagonal entries).
    pub fn edge_count(&self) -> usize {
        (0..self.n()).map(|j| self.w.col_as_slice(j).iter().filter(|x| x.is_finite()).count() - 1).sum()
    }

    /// These weights with every edge between distinct nodes raised to at least `floor`.
    pub fn with_floor(&self, floor: f32) -> Weights {
        let mut w = self.w.clone();
        for j in 0..w.ncols() {
            for (i, x) in w.col_as_slice_mut(j).iter_mut().enumerate() {
                if i != j {
                    *x = x.max(floor);
                }
            }
        }
        Weights { w }
    }

    /// The τ clip: every edge longer than `tau` becomes `+∞` (the diagonal stays 0).
    ///
    /// With `keep_best_incoming`, each node also keeps its shortest incoming edge(s) when
    /// those are longer than `tau`, as the authors' `clip_dist(reserve=True)` does: the
    /// threshold for edges into `j` is `max(tau, min_{i≠j} w[i][j])`, so every node with any
    /// finite incoming estimate stays reachable, and ties at the minimum are all kept.
    /// Fails with [`Error::Input`] unless `tau ≥ 0` (`+∞` keeps everything).
    pub fn clip(&self, tau: f32, keep_best_incoming: bool) -> Result<Weights> {
        if tau.is_nan() || tau < 0.0 {
            return Err(Error::input(format!("the clip threshold τ = {tau} must be ≥ 0")));
        }
        let n = self.n();
        let mut w = self.w.clone();
        for j in 0..n {
            let col = w.col_as_slice_mut(j);
            let mut limit = tau;
            if keep_best_incoming {
                let best = col
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != j)
                    .fold(f32::INFINITY, |m, (_, &x)| m.min(x));
                limit = limit.max(best);
            }
            for x in col.iter_mut() {
                if *x > limit {
                    *x = f32::INFINITY;
                }
            }
        }
        Ok(Weights { w })
    }

    /// All-pairs shortest paths by `method`, using the current rayon pool for large graphs
    /// (smaller ones run on the calling thread). Panics when `method` fails
    /// [`ShortestPath::validate`] (a soft temperature that is not `> 0`).
    pub fn shortest_paths(&self, method: ShortestPath) -> ShortestPaths {
        if let Err(e) = method.validate() {
            panic!("{e}");
        }
        match method {
            ShortestPath::Exact => {
                let (dist, next) = floyd_warshall(&self.w);
                ShortestPaths { dist, next }
            }
            ShortestPath::Soft { rounds, temperature } => {
                let dist = soft_min_plus(&self.w, rounds, temperature);
                let next = greedy_next_hops(&self.w, &dist);
                ShortestPaths { dist, next }
            }
        }
    }
}

/// How all-pairs distances are computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShortestPath {
    /// Exact shortest paths (Floyd–Warshall), with next hops that rebuild them. The paper's
    /// method and our default.
    Exact,
    /// The authors' soft min-plus: `D⁰ = W`, then `rounds` times
    ///
    /// `Dʳ[i][j] = Σ_k p_k · x_k`, where `x_k = Dʳ⁻¹[i][k] + Dʳ⁻¹[k][j]` and
    /// `p_k = exp(−x_k / T) / Σ_l exp(−x_l / T)` (terms with `x_k = +∞` get weight 0; all
    /// infinite gives `+∞`),
    ///
    /// i.e. matrix "squaring" in the min-plus semiring with the min replaced by the
    /// softmax-weighted mean, `T = temperature`. The diagonal is not reset between rounds, as
    /// in the authors' code. `rounds` squarings cover paths of up to `2^rounds` edges.
    ///
    /// Every entry is a weighted mean of candidate sums, none shorter than the true shortest
    /// path, so `D ≥` the exact distances always; as `T → 0` the mean tends to the minimum
    /// and `D` to the exact distances. Next hops are then the greedy
    /// `argmin_k w[i][k] + D[k][j]`, which need not form loop-free paths.
    ///
    /// The authors write `softmax(heat · V)` on values `V = −d` with `heat = 0.9`: that is
    /// `T = 1 / 0.9`, see [`ShortestPath::AUTHORS_SOFT`].
    Soft {
        /// Squaring rounds (the authors use 20).
        rounds: u32,
        /// Softmax temperature `T > 0`, in distance units.
        temperature: f32,
    },
}

impl ShortestPath {
    /// The authors' setting: 20 rounds, `heat = 0.9` (`T = 1 / 0.9`).
    pub const AUTHORS_SOFT: ShortestPath = ShortestPath::Soft { rounds: 20, temperature: 1.0 / 0.9 };

    /// Fail with [`Error::Input`] unless a soft temperature is `> 0` (finite or not; `rounds`
    /// may be 0, which leaves the weights as they are).
    pub fn validate(&self) -> Result<()> {
        match *self {
            ShortestPath::Soft { temperature, .. } if temperature.is_nan() || temperature <= 0.0 => {
                Err(Error::input(format!("the soft min-plus temperature must be > 0, not {temperature}")))
            }
            _ => Ok(()),
        }
    }
}

/// All-pairs distances and next hops, `(source, destination)`.
#[derive(Clone, Debug)]
pub struct ShortestPaths {
    dist: Mat<f32>,
    next: Mat<u32>,
}

impl ShortestPaths {
    /// The number of nodes.
    pub fn n(&self) -> usize {
        self.dist.nrows()
    }

    /// The distance from `src` to `dst` (`+∞` when unreachable).
    pub fn distance(&self, src: usize, dst: usize) -> f32 {
        self.dist[(src, dst)]
    }

    /// The distance matrix.
    pub fn distances(&self) -> &Mat<f32> {
        &self.dist
    }

    /// The node after `src` on the way to `dst` (`src` itself when `src == dst`), or `None`
    /// when `dst` is unreachable.
    pub fn next_hop(&self, src: usize, dst: usize) -> Option<usize> {
        let h = self.next[(src, dst)];
        (h != NO_HOP).then_some(h as usize)
    }

    /// The next-hop matrix, [`NO_HOP`] where there is no path.
    pub fn next_hops(&self) -> &Mat<u32> {
        &self.next
    }

    /// The nodes of the path `src, …, dst` (just `[src]` when they are equal), or `None` when
    /// `dst` is unreachable or the next hops revisit a node (possible only for soft distances).
    /// For exact distances the edge weights along the path sum to `distance(src, dst)`.
    pub fn path(&self, src: usize, dst: usize) -> Option<Vec<usize>> {
        let mut path = vec![src];
        let mut at = src;
        while at != dst {
            at = self.next_hop(at, dst)?;
            // A loop-free path visits each node at most once.
            if path.len() == self.n() {
                return None;
            }
            path.push(at);
        }
        Some(path)
    }

    /// `out[i] = min_j D[i][j] + to_target[j]`: the distance from every node to an outside
    /// target (a goal) reached from node `j` at cost `to_target[j]` (`+∞` for no link), and
    /// that `j`, the node the route leaves the graph from ([`NO_HOP`] where there is no route;
    /// the lowest index on ties). `O(n²)`, so a new goal costs a column, not a rebuild. Panics
    /// unless the length is `n`.
    pub fn min_plus_column(&self, to_target: &[f32]) -> (Vec<f32>, Vec<u32>) {
        let n = self.n();
        assert_eq!(to_target.len(), n, "one target distance per node");
        let mut out = vec![f32::INFINITY; n];
        let mut exit = vec![NO_HOP; n];
        for (j, &s) in to_target.iter().enumerate() {
            if s == f32::INFINITY {
                continue;
            }
            for ((o, e), &d) in out.iter_mut().zip(exit.iter_mut()).zip(self.dist.col_as_slice(j)) {
                let c = d + s;
                if c < *o {
                    (*o, *e) = (c, j as u32);
                }
            }
        }
        (out, exit)
    }
}

/// Counts that describe a graph and its shortest paths.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GraphSummary {
    /// Nodes.
    pub nodes: usize,
    /// Edges (finite off-diagonal weights).
    pub edges: usize,
    /// Ordered pairs `(i, j)`, `i ≠ j`, with no path from `i` to `j`.
    pub unreachable_pairs: usize,
    /// Strongly connected components (every node reaches every other inside one).
    pub strong_components: usize,
    /// Nodes in the largest strongly connected component.
    pub largest_strong_component: usize,
    /// Weakly connected components (connected when edge directions are ignored).
    pub weak_components: usize,
}

impl GraphSummary {
    /// The summary of `weights`; unreachable pairs are counted from `paths`' distances.
    pub fn new(weights: &Weights, paths: &ShortestPaths) -> Self {
        let n = weights.n();
        let unreachable_pairs =
            (0..n).map(|j| paths.dist.col_as_slice(j).iter().filter(|d| **d == f32::INFINITY).count()).sum();
        let labels = strong_components(weights);
        let strong = labels.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        let mut sizes = vec![0usize; strong];
        for &c in &labels {
            sizes[c as usize] += 1;
        }
        GraphSummary {
            nodes: n,
            edges: weights.edge_count(),
            unreachable_pairs,
            strong_components: strong,
            largest_strong_component: sizes.into_iter().max().unwrap_or(0),
            weak_components: weak_components(weights),
        }
    }
}

/// The strongly connected component of every node, numbered `0..` in order of each
/// component's lowest node. Kosaraju's two depth-first passes over the dense matrix, `O(n²)`.
pub fn strong_components(weights: &Weights) -> Vec<u32> {
    let n = weights.n();
    // Pass 1: finishing order of a DFS along edges.
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<(usize, usize)> = Vec::new();
    for root in 0..n {
        if seen[root] {
            continue;
        }
        seen[root] = true;
        stack.push((root, 0));
        while let Some((v, from)) = stack.pop() {
            match (from..n).find(|&u| !seen[u] && weights.is_edge(v, u)) {
                Some(u) => {
                    stack.push((v, u + 1));
                    seen[u] = true;
                    stack.push((u, 0));
                }
                None => order.push(v),
            }
        }
    }
    // Pass 2: against the edges, in reverse finishing order; each tree is one component.
    let mut raw = vec![u32::MAX; n];
    let mut count = 0u32;
    let mut todo = Vec::new();
    for &root in order.iter().rev() {
        if raw[root] != u32::MAX {
            continue;
        }
        raw[root] = count;
        todo.push(root);
        while let Some(v) = todo.pop() {
            for (u, label) in raw.iter_mut().enumerate() {
                if *label == u32::MAX && weights.is_edge(u, v) {
                    *label = count;
                    todo.push(u);
                }
            }
        }
        count += 1;
    }
    // Renumber by lowest member so labels do not depend on DFS details.
    let mut rename = vec![u32::MAX; count as usize];
    let mut next = 0;
    raw.iter()
        .map(|&c| {
            if rename[c as usize] == u32::MAX {
                rename[c as usize] = next;
                next += 1;
            }
            rename[c as usize]
        })
        .collect()
}

/// The number of weakly connected components (union–find over the edges).
pub fn weak_components(weights: &Weights) -> usize {
    let n = weights.n();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    let mut components = n;
    for j in 0..n {
        for i in 0..n {
            if weights.is_edge(i, j) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                if a != b {
                    parent[a] = b;
                    components -= 1;
                }
            }
        }
    }
    components
}

/// Whether to split the per-`k` work of an `n`-node graph across the rayon pool.
fn parallel(n: usize) -> bool {
    n >= PARALLEL_MIN_NODES && rayon::current_num_threads() > 1
}

/// The soft min-plus of [`ShortestPath::Soft`].
fn soft_min_plus(w: &Mat<f32>, rounds: u32, temperature: f32) -> Mat<f32> {
    let n = w.nrows();
    let mut cur = w.clone();
    let mut new = Mat::from_fn(n, n, |_, _| 0.0f32);
    for _ in 0..rounds {
        soft_square(&cur, &mut new, 1.0 / temperature);
        std::mem::swap(&mut cur, &mut new);
    }
    cur
}

/// One soft squaring `new = old ⊗ old`, a column of `new` at a time. Two passes per column:
/// the hard minimum `m` first, then the weights `exp(−(x − m)/T)` relative to it, so the
/// largest weight is exactly 1 and nothing overflows: `new = m + Σ e·(x − m) / Σ e`.
fn soft_square(old: &Mat<f32>, new: &mut Mat<f32>, inv_t: f32) {
    let n = old.nrows();
    let cols: Vec<&[f32]> = (0..n).map(|k| old.col_as_slice(k)).collect();
    let mut out_cols = columns_mut(new);
    if parallel(n) {
        let chunk = PARALLEL_MIN_WORK.div_ceil(n * n).max(1);
        out_cols.par_chunks_mut(chunk).enumerate().for_each(|(c, outs)| {
            let mut scratch = vec![0.0f32; 2 * n];
            for (jj, out) in outs.iter_mut().enumerate() {
                soft_column(&cols, c * chunk + jj, out, &mut scratch, inv_t);
            }
        });
    } else {
        let mut scratch = vec![0.0f32; 2 * n];
        for (j, out) in out_cols.iter_mut().enumerate() {
            soft_column(&cols, j, out, &mut scratch, inv_t);
        }
    }
}

/// Column `j` of a soft squaring of the matrix whose columns are `cols`, into `out`; `scratch`
/// holds `2n` floats. Kept out of line: inlined into rayon's closures the loops lost their
/// vectorisation (3× the CPU time).
#[inline(never)]
fn soft_column(cols: &[&[f32]], j: usize, out: &mut [f32], scratch: &mut [f32], inv_t: f32) {
    let n = cols.len();
    let dj = cols[j];
    let out = &mut out[..n];
    let (sum, acc) = scratch.split_at_mut(n);
    let acc = &mut acc[..n];
    // exp(−87) is about the smallest normal f32; weights below it are taken as 0.
    let cutoff = 87.0 / inv_t;
    out.fill(f32::INFINITY);
    for (k, &s) in dj.iter().enumerate() {
        if s == f32::INFINITY {
            continue;
        }
        let dk = &cols[k][..n];
        for i in 0..n {
            let c = dk[i] + s;
            out[i] = if c < out[i] { c } else { out[i] };
        }
    }
    sum.fill(0.0);
    acc.fill(0.0);
    for (k, &s) in dj.iter().enumerate() {
        if s == f32::INFINITY {
            continue;
        }
        let dk = &cols[k][..n];
        for i in 0..n {
            let gap = (dk[i] + s) - out[i];
            // False for NaN (∞ − ∞ where nothing is reachable) and for gap = ∞, as wanted.
            let live = ((gap <= cutoff) as u32).wrapping_neg();
            let g = if gap < cutoff { gap } else { cutoff };
            let e = f32::from_bits(exp_nonpositive(-g * inv_t).to_bits() & live);
            sum[i] += e;
            acc[i] += e * g;
        }
    }
    for i in 0..n {
        if out[i].is_finite() {
            out[i] += acc[i] / sum[i];
        }
    }
}

/// `exp(u)` for `u ∈ [−87, 0]` (NaN in, garbage out; callers mask it), written with plain
/// arithmetic and bit operations so loops over it vectorise, unlike the libm call.
/// `exp(u) = 2ⁿ · exp(r)` with `n = round(u / ln 2)`, `|r| ≤ ln 2 / 2`, and a degree-6 Taylor
/// polynomial for `exp(r)`: relative error below 3e-7.
#[inline(always)]
fn exp_nonpositive(u: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split in two so `n · LN2_HI` is exact (Cody–Waite).
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Adding 1.5 · 2²³ rounds to an integer held in the low mantissa bits.
    const SHIFT: f32 = 12_582_912.0;
    let shifted = u * LOG2_E + SHIFT;
    let n = shifted - SHIFT;
    let r = (u - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // 2ⁿ from n's two's complement in the low bits. Wrapping arithmetic on purpose: the
    // profile keeps overflow checks on, and their branches would stop the loop vectorising.
    let scale = shifted.to_bits().wrapping_sub(SHIFT.to_bits()).wrapping_add(127) << 23;
    p * f32::from_bits(scale)
}

/// Greedy next hops from distances: `argmin_{k ≠ i, w[i][k] < ∞} w[i][k] + D[k][j]`, lowest
/// `k` on ties; `i` itself for `i == j` and [`NO_HOP`] where `D[i][j] = ∞`.
fn greedy_next_hops(w: &Mat<f32>, dist: &Mat<f32>) -> Mat<u32> {
    let n = w.nrows();
    // Without self-loops, so a node never names itself as its next hop.
    let w_off = Mat::from_fn(n, n, |i, k| if i == k { f32::INFINITY } else { w[(i, k)] });
    let wcols: Vec<&[f32]> = (0..n).map(|k| w_off.col_as_slice(k)).collect();
    let mut next = Mat::from_fn(n, n, |_, _| NO_HOP);
    let mut hcols = columns_mut(&mut next);
    if parallel(n) {
        let chunk = PARALLEL_MIN_WORK.div_ceil(n * n).max(1);
        hcols.par_chunks_mut(chunk).enumerate().for_each(|(c, hs)| {
            let mut best = vec![0.0f32; n];
            for (jj, hj) in hs.iter_mut().enumerate() {
                greedy_column(&wcols, dist.col_as_slice(c * chunk + jj), c * chunk + jj, hj, &mut best);
            }
        });
    } else {
        let mut best = vec![0.0f32; n];
        for (j, hj) in hcols.iter_mut().enumerate() {
            greedy_column(&wcols, dist.col_as_slice(j), j, hj, &mut best);
        }
    }
    next
}

/// Next hops into destination `j` (distance column `dj`) over the off-diagonal weight columns
/// `wcols`, into `hj`; `best` is scratch. Out of line, like [`soft_column`].
#[inline(never)]
fn greedy_column(wcols: &[&[f32]], dj: &[f32], j: usize, hj: &mut [u32], best: &mut [f32]) {
    let n = wcols.len();
    let (dj, hj, best) = (&dj[..n], &mut hj[..n], &mut best[..n]);
    best.fill(f32::INFINITY);
    for (k, &s) in dj.iter().enumerate() {
        if s == f32::INFINITY {
            continue;
        }
        let wk = &wcols[k][..n];
        for i in 0..n {
            let c = wk[i] + s;
            let b = best[i];
            // Bit selects, as in Floyd–Warshall's `relax`, to keep the loop vectorised.
            let better = ((c < b) as u32).wrapping_neg();
            best[i] = f32::from_bits((c.to_bits() & better) | (b.to_bits() & !better));
            hj[i] = (k as u32 & better) | (hj[i] & !better);
        }
    }
    for i in 0..n {
        if i == j {
            hj[i] = j as u32;
        } else if dj[i] == f32::INFINITY {
            hj[i] = NO_HOP;
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    const INF: f32 = f32::INFINITY;

    /// Single-source shortest paths by the O(n²) textbook Dijkstra over a row-major matrix.
    fn dijkstra(w: &Weights, src: usize) -> Vec<f32> {
        let n = w.n();
        let mut dist = vec![INF; n];
        let mut done = vec![false; n];
        dist[src] = 0.0;
        for _ in 0..n {
            let Some(v) =
                (0..n).filter(|&v| !done[v] && dist[v] < INF).min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
            else {
                break;
            };
            done[v] = true;
            for u in 0..n {
                if w.is_edge(v, u) {
                    dist[u] = dist[u].min(dist[v] + w.get(v, u));
                }
            }
        }
        dist
    }

    /// Random square weights: a third missing, some zero, the rest integers or fractions.
    fn graph(max_n: usize, integer: bool) -> impl Strategy<Value = Weights> {
        (1..=max_n).prop_flat_map(move |n| {
            prop::collection::vec((0u8..10, 0.0f32..10.0), n * n).prop_map(move |cells| {
                let values: Vec<f32> = cells
                    .iter()
                    .map(|&(kind, x)| match kind {
                        0..=2 => INF,
                        3 => 0.0,
                        _ if integer => x.floor(),
                        _ => x,
                    })
                    .collect();
                Weights::from_row_major(n, &values).unwrap()
            })
        })
    }

    fn check_paths(w: &Weights, sp: &ShortestPaths, tol: f32) -> std::result::Result<(), TestCaseError> {
        let n = w.n();
        for i in 0..n {
            let reference = dijkstra(w, i);
            for (j, &want) in reference.iter().enumerate() {
                let d = sp.distance(i, j);
                prop_assert!(
                    d == want || (d - want).abs() <= tol * (1.0 + want),
                    "D[{}][{}] = {} but Dijkstra says {}",
                    i,
                    j,
                    d,
                    want
                );
                match sp.path(i, j) {
                    None => prop_assert_eq!(d, INF, "no path rebuilt for {} → {}", i, j),
                    Some(path) => {
                        prop_assert!(d < INF);
                        prop_assert_eq!(path[0], i);
                        prop_assert_eq!(*path.last().unwrap(), j);
                        let mut seen = path.clone();
                        seen.sort_unstable();
                        seen.dedup();
                        prop_assert_eq!(seen.len(), path.len(), "path {:?} revisits a node", path);
                        let total: f32 = path.windows(2).map(|e| w.get(e[0], e[1])).sum();
                        prop_assert!(path.windows(2).all(|e| w.is_edge(e[0], e[1])));
                        prop_assert!(
                            (total - d).abs() <= tol * (1.0 + d),
                            "path {:?} sums to {} not {}",
                            path,
                            total,
                            d
                        );
                    }
                }
            }
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn floyd_warshall_matches_dijkstra_exactly_on_integer_weights(w in graph(40, true)) {
            // Integer sums are exact in f32, so any order of addition gives the same distance.
            let sp = w.shortest_paths(ShortestPath::Exact);
            check_paths(&w, &sp, 0.0)?;
        }

        #[test]
        fn floyd_warshall_matches_dijkstra_on_real_weights(w in graph(40, false)) {
            let sp = w.shortest_paths(ShortestPath::Exact);
            check_paths(&w, &sp, 1e-5)?;
        }

        #[test]
        fn soft_min_plus_never_undercuts_and_keeps_reachability(w in graph(12, false), t in 0.05f32..3.0) {
            let exact = w.shortest_paths(ShortestPath::Exact);
            let soft = w.shortest_paths(ShortestPath::Soft { rounds: 20, temperature: t });
            for i in 0..w.n() {
                for j in 0..w.n() {
                    let (e, s) = (exact.distance(i, j), soft.distance(i, j));
                    prop_assert_eq!(e.is_finite(), s.is_finite(), "reachability of {} → {}", i, j);
                    // Each entry is a mean of sums that are each ≥ the shortest path.
                    prop_assert!(e == INF || s >= e - 1e-5 * (1.0 + e), "soft {} < exact {} at {} → {}", s, e, i, j);
                    prop_assert_eq!(soft.next_hop(i, j).is_some(), e.is_finite());
                }
            }
        }
    }

    /// The case proptest once shrank `soft_min_plus_never_undercuts_and_keeps_reachability` to
    /// (core/proptest-regressions/graph.txt), kept as a plain test: two nodes without an edge
    /// between them at the lowest temperature.
    #[test]
    fn soft_min_plus_keeps_two_unlinked_nodes_unreachable() {
        let w = Weights::from_row_major(2, &[0.0, INF, INF, 0.0]).unwrap();
        let soft = w.shortest_paths(ShortestPath::Soft { rounds: 20, temperature: 0.05 });
        assert_eq!((soft.distance(0, 1), soft.distance(1, 0)), (INF, INF));
        assert_eq!((soft.next_hop(0, 1), soft.next_hop(1, 0)), (None, None));
        assert_eq!((soft.distance(0, 0), soft.distance(1, 1)), (0.0, 0.0));
    }

    #[test]
    fn paths_through_zero_weight_edges_and_unreachable_nodes() {
        // 0 → 1 → 2 at zero cost, 2 → 0 at zero cost (a zero cycle), 3 isolated, 0 → 3 missing.
        let w = Weights::from_row_major(
            4,
            &[0.0, 0.0, 5.0, INF, INF, 0.0, 0.0, INF, 0.0, INF, 0.0, INF, INF, INF, INF, 0.0],
        )
        .unwrap();
        let sp = w.shortest_paths(ShortestPath::Exact);
        assert_eq!(sp.distance(0, 2), 0.0);
        assert_eq!(sp.path(0, 2), Some(vec![0, 1, 2]));
        assert_eq!(sp.path(2, 1), Some(vec![2, 0, 1]));
        assert_eq!(sp.path(3, 3), Some(vec![3]));
        assert_eq!(sp.path(0, 3), None);
        assert_eq!(sp.next_hop(0, 3), None);
        assert_eq!(sp.next_hop(1, 1), Some(1));
        let summary = GraphSummary::new(&w, &sp);
        assert_eq!(
            summary,
            GraphSummary {
                nodes: 4,
                edges: 4,
                unreachable_pairs: 6,
                strong_components: 2,
                largest_strong_component: 3,
                weak_components: 2,
            }
        );
    }

    #[test]
    fn components_of_a_chain_and_a_cycle() {
        // 0 → 1 → 2 (a chain: three strong components, one weak), 3 ⇄ 4, 5 alone.
        let mut m = vec![INF; 36];
        for (a, b) in [(0, 1), (1, 2), (3, 4), (4, 3)] {
            m[a * 6 + b] = 1.0;
        }
        let w = Weights::from_row_major(6, &m).unwrap();
        assert_eq!(strong_components(&w), vec![0, 1, 2, 3, 3, 4]);
        assert_eq!(weak_components(&w), 3);
        let summary = GraphSummary::new(&w, &w.shortest_paths(ShortestPath::Exact));
        // Reachable ordered pairs: 0→1, 0→2, 1→2, 3→4, 4→3, out of 30.
        assert_eq!(summary.unreachable_pairs, 25);
        assert_eq!((summary.strong_components, summary.largest_strong_component), (5, 2));
    }

    #[test]
    fn constructors_normalise_and_reject() {
        let w = Weights::from_row_major(2, &[3.0, -1.0, 2.0, 7.0]).unwrap();
        assert_eq!((w.get(0, 0), w.get(0, 1), w.get(1, 0), w.get(1, 1)), (0.0, 0.0, 2.0, 0.0));
        assert!(matches!(Weights::from_row_major(2, &[0.0, f32::NAN, 1.0, 0.0]), Err(Error::NonFinite(_))));
        assert!(matches!(Weights::from_row_major(2, &[0.0; 3]), Err(Error::Input(_))));
        assert!(matches!(Weights::from_mat(Mat::from_fn(2, 3, |_, _| 1.0)), Err(Error::Input(_))));
        for t in [0.0, -1.0, f32::NAN] {
            let bad = ShortestPath::Soft { rounds: 2, temperature: t };
            assert!(matches!(bad.validate(), Err(Error::Input(_))), "temperature {t}");
            let run = std::panic::catch_unwind(|| w.shortest_paths(bad));
            assert!(run.is_err(), "temperature {t} was accepted");
        }
        assert!(ShortestPath::AUTHORS_SOFT.validate().is_ok() && ShortestPath::Exact.validate().is_ok());
        let zero_rounds = w.shortest_paths(ShortestPath::Soft { rounds: 0, temperature: 1.0 });
        assert_eq!(zero_rounds.distance(1, 0), 2.0, "no rounds leave the weights");
        let empty = Weights::from_row_major(0, &[]).unwrap();
        let sp = empty.shortest_paths(ShortestPath::Exact);
        assert_eq!(sp.n(), 0);
        assert_eq!(GraphSummary::new(&empty, &sp).strong_components, 0);
    }

    /// Edge `i → j` weights for the clip cases; node 3's only incoming edges are long.
    fn clip_case() -> Weights {
        #[rustfmt::skip]
        let m = [
            0.0, 2.0, 9.0, 8.0,
            1.0, 0.0, 3.0, 6.0,
            4.0, 5.0, 0.0, 6.0,
            INF, 7.0, 2.5, 0.0,
        ];
        Weights::from_row_major(4, &m).unwrap()
    }

    #[test]
    fn tau_clip_drops_long_edges() {
        let c = clip_case().clip(3.0, false).unwrap();
        let kept: Vec<(usize, usize)> =
            (0..4).flat_map(|i| (0..4).map(move |j| (i, j))).filter(|&(i, j)| c.is_edge(i, j)).collect();
        assert_eq!(kept, vec![(0, 1), (1, 0), (1, 2), (3, 2)]);
        assert_eq!(c.edge_count(), 4);
        assert!((0..4).all(|i| c.get(i, i) == 0.0));
        assert_eq!(c.get(0, 2), INF);
        assert_eq!(c.get(1, 2), 3.0, "an edge of exactly τ is kept");
        assert!(clip_case().clip(f32::NAN, false).is_err());
        assert!(clip_case().clip(-1.0, false).is_err());
        assert_eq!(clip_case().clip(INF, false).unwrap().edge_count(), 11);
    }

    #[test]
    fn best_incoming_edge_survives_the_clip() {
        let c = clip_case().clip(3.0, true).unwrap();
        // Into 3 the shortest estimates are 6 (from 1 and from 2, a tie): both are kept, the
        // 8 from node 0 is not. Columns 0–2 already have an edge within τ, so they are as before.
        assert_eq!((c.get(0, 3), c.get(1, 3), c.get(2, 3)), (INF, 6.0, 6.0));
        assert_eq!(c.edge_count(), 6);
        let plain = c.shortest_paths(ShortestPath::Exact);
        let clipped = clip_case().clip(3.0, false).unwrap().shortest_paths(ShortestPath::Exact);
        assert_eq!(clipped.distance(0, 3), INF);
        assert_eq!(plain.distance(0, 3), 8.0); // 0 → 1 → 3
        assert_eq!(plain.path(0, 3), Some(vec![0, 1, 3]));
    }

    #[test]
    fn min_plus_column_matches_brute_force() {
        let w = clip_case();
        let sp = w.shortest_paths(ShortestPath::Exact);
        let to_goal = [INF, 4.0, 1.0, INF];
        let (got, exit) = sp.min_plus_column(&to_goal);
        for (i, &g) in got.iter().enumerate() {
            let want = (0..4).map(|j| sp.distance(i, j) + to_goal[j]).fold(INF, f32::min);
            assert_eq!(g, want);
            let j = exit[i] as usize;
            assert_eq!(sp.distance(i, j) + to_goal[j], want, "exit of {i}");
        }
        assert_eq!((got[3], exit[3]), (3.5, 2)); // 3 → 2 (2.5), then 1 to the goal
    }

    /// Integer weights with no zero-weight cycle: every candidate sum is an integer, so
    /// candidates that are not minimal trail the minimum by at least 1.
    fn integer_graph() -> Weights {
        #[rustfmt::skip]
        let m = [
            0.0, 3.0, INF, INF, 9.0, INF,
            INF, 0.0, 1.0, INF, INF, INF,
            2.0, INF, 0.0, 4.0, INF, INF,
            INF, INF, INF, 0.0, 1.0, 2.0,
            INF, 1.0, INF, INF, 0.0, INF,
            INF, INF, INF, INF, INF, 0.0,
        ];
        Weights::from_row_major(6, &m).unwrap()
    }

    fn max_error(w: &Weights, method: ShortestPath) -> f32 {
        let exact = w.shortest_paths(ShortestPath::Exact);
        let soft = w.shortest_paths(method);
        let mut worst = 0.0f32;
        for i in 0..w.n() {
            for j in 0..w.n() {
                let (e, s) = (exact.distance(i, j), soft.distance(i, j));
                if e.is_finite() {
                    worst = worst.max(s - e);
                } else {
                    assert_eq!(s, INF);
                }
            }
        }
        worst
    }

    #[test]
    fn soft_min_plus_approaches_exact_as_the_temperature_falls() {
        // Per round the soft mean exceeds the hard minimum by at most Σ_k g_k·exp(−g_k/T) over
        // the non-minimal gaps g_k ≥ 1 (< 6·e^{−33} at T = 0.03), and an entry's excess at most
        // doubles from one round to the next, so 20 rounds leave < 2²⁰ · 6 · e^{−33} ≈ 3e-8:
        // only f32 rounding remains.
        let w = integer_graph();
        let cold = max_error(&w, ShortestPath::Soft { rounds: 20, temperature: 0.03 });
        assert!(cold <= 1e-4, "T = 0.03 is {cold} from exact");
        // Hot, the mean leans on non-minimal candidates and visibly overestimates.
        let hot = max_error(&w, ShortestPath::Soft { rounds: 20, temperature: 1.0 });
        assert!(hot > 0.1, "T = 1 only {hot} from exact");
        let authors = max_error(&w, ShortestPath::AUTHORS_SOFT);
        assert!(authors > 0.1);
        // Too few rounds cannot reach everything: 1 round covers paths of ≤ 2 edges.
        let exact = w.shortest_paths(ShortestPath::Exact);
        let short = w.shortest_paths(ShortestPath::Soft { rounds: 1, temperature: 0.03 });
        assert_eq!(exact.distance(0, 5), 10.0); // 0 → 1 → 2 → 3 → 5, the only way in
        assert_eq!(short.distance(0, 5), INF);
        // Greedy next hops on the cold distances follow the exact shortest paths here.
        let cold_paths = w.shortest_paths(ShortestPath::Soft { rounds: 20, temperature: 0.03 });
        assert_eq!(cold_paths.path(0, 5), Some(vec![0, 1, 2, 3, 5]));
    }

    #[test]
    fn fast_exp_matches_libm() {
        let mut worst = 0.0f32;
        for step in 0..=870_000 {
            let u = -(step as f32) * 1e-4;
            let (got, want) = (exp_nonpositive(u), u.exp());
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 3e-7, "relative error {worst}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn parallel_runs_match_serial_ones() {
        let n = 200;
        let mut r = crate::rng::rng(5, 0);
        use rand::Rng as _;
        let w = Weights::from_fn(n, |_, _| if r.random_bool(0.7) { INF } else { r.random_range(0.0..10.0) })
            .unwrap();
        let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for method in [ShortestPath::Exact, ShortestPath::Soft { rounds: 3, temperature: 0.5 }] {
            let one = pool(1).install(|| w.shortest_paths(method));
            let two = pool(2).install(|| w.shortest_paths(method));
            for j in 0..n {
                assert_eq!(one.distances().col_as_slice(j), two.distances().col_as_slice(j));
                assert_eq!(one.next_hops().col_as_slice(j), two.next_hops().col_as_slice(j));
            }
        }
    }
}
