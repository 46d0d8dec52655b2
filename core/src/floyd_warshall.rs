//! Exact all-pairs shortest paths with next hops: Floyd–Warshall blocked over `k` so that each
//! matrix entry is loaded once per block of steps instead of once per step, and bit-identical
//! to the textbook k-outer loop.
//!
//! The textbook loop is memory-bound beyond a few hundred nodes: every step `k` streams the
//! whole distance and next-hop matrices (8 MB at 1,000 nodes) through the cache. The classic
//! blocked algorithm (Venkataraman et al., 2003) fixes that, but relaxes the off-panel tiles
//! with the panel's values *after* the whole block, which sums other path splits and so can
//! differ from the textbook loop in the last bit. This one keeps the textbook's operands.
//! Step `k` updates `D[i][j] ← min(D[i][j], D[i][k] + D[k][j])` with `D[i][k]` and `D[k][j]`
//! as they stand after step `k − 1`; for a block `K = kb..ke` of steps:
//!
//! 1. The `b × b` diagonal block `D[K][K]` only ever reads itself, so the textbook steps run
//!    on a copy of it first, recording row `k` at step `k` (`D[k][K]`) and column `k` at step
//!    `k` (`D[K][k]`). That is `b³` work.
//! 2. *Snapshots*: column `k` at step `k`, every row, distances and hops. Entry `D[i][k]` meets
//!    steps `kb..k` only, each with the snapshot `D[i][k′]` and the recorded `D[k′][k]`, so
//!    each row tile builds its snapshots from the columns' initial values alone
//!    (`n · b² / 2` work, in registers).
//! 3. *Pivot values*: for every column `j`, `D[k][j]` at step `k` for each `k ∈ K`. Entry
//!    `D[k][j]` starts from its initial value and meets `D[k][k′] + D[k′][j]` for the earlier
//!    steps `k′` in order — a forward substitution of `b² / 2` per column, 16 columns a
//!    vector. Only the values are needed (the hops come in phase 4).
//! 4. Every entry of the matrix then takes the block's steps in order against the snapshots
//!    and its column's pivot values: `n² · b` work in register tiles of `T` rows (32 under AVX-512, 8 otherwise) ×
//!    `COLS` columns that stay in registers for the whole block (a min-plus rank-1 update per
//!    step, as a matrix-multiply kernel does it), over row panels whose snapshots stay in L2.
//!
//! Every entry meets the textbook's sums in the textbook's order, so distances and next hops
//! equal the textbook loop's to the bit (property-tested). Rows are padded to whole tiles
//! (unreachable, no hop), so the kernel never takes a slow path for a partial tile. The kernels
//! are compiled for AVX-512 and AVX2 beside the build's baseline and picked at run time;
//! columns (phases 3–4) and row tiles (phase 2) are split across the rayon pool.
//!
//! Hand-written because no maintained crate offers a min-plus closure with next hops; the
//! loops are plain Rust that LLVM vectorises, the only `unsafe` is calling the AVX variants
//! after checking the CPU has them.
use faer::Mat;
use rayon::prelude::*;

/// The next-hop entry for "no path".
pub const NO_HOP: u32 = u32::MAX;

/// Steps per block: 64 steps of snapshots (distance and hop) for 512 rows are 256 KiB.
pub const BLOCK: usize = 64;

/// Rows of one register tile under AVX-512: two 16-lane vectors of distances and two of hops
/// per column, so a tile's `COLS × T` of each take 16 of the 32 vector registers.
const TILE_AVX512: usize = 32;

/// Rows of one register tile under AVX2 (one 8-lane vector per column: 8 of its 16 registers;
/// 32 rows spilled and ran at half the speed on a first-generation Zen, BENCHMARKS.md) and the
/// baseline (two 4-lane vectors).
const TILE_NARROW: usize = 8;

/// Columns the tile kernel relaxes together, so that each snapshot load serves this many
/// columns: `COLS × T` distances and hops stay in registers for a tile of `T` rows.
/// [`relax_tiles`] is written out for exactly four.
const COLS: usize = 4;

/// Rows of one row panel: their snapshots for one block, `ROW_PANEL × BLOCK × 8` bytes, stay in L2.
const ROW_PANEL: usize = 512;

/// Columns phase 3 takes together (one AVX-512 vector).
const LANES: usize = 16;

/// Below this many nodes a block is too little work to split across threads.
const PARALLEL_MIN_NODES: usize = 192;

/// Columns one rayon task takes at least (a multiple of `COLS`).
const PARALLEL_MIN_COLUMNS: usize = 16;

/// Row tiles one rayon task snapshots at least.
const PARALLEL_MIN_TILES: usize = 4;

const INF: f32 = f32::INFINITY;

/// The instruction set the kernels are compiled for, narrowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// The build's target (SSE2 on x86-64): always available.
    Baseline,
    /// AVX2 (8 lanes).
    Avx2,
    /// AVX-512F (16 lanes).
    Avx512,
}

impl Isa {
    /// The widest instruction set this CPU has.
    pub fn best() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Baseline
    }

    /// Every instruction set this CPU can run, narrowest first.
    pub fn available() -> Vec<Isa> {
        let best = Isa::best();
        [Isa::Baseline, Isa::Avx2, Isa::Avx512].into_iter().filter(|&i| i <= best).collect()
    }
}

/// `fn $name(isa, args…)`: `$body(args…)` compiled for `isa` (the AVX variants are the same
/// code built with wider vectors, called only after `floyd_warshall_with` asserted the CPU
/// has them); `fn $name<T>` passes the tile height `T` on.
macro_rules! for_each_isa {
    (fn $name:ident $(<$t:ident>)? => $body:ident($($arg:ident: $ty:ty),* $(,)?)) => {
        #[allow(clippy::too_many_arguments)]
        fn $name<$(const $t: usize)?>(isa: Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[allow(clippy::too_many_arguments)]
            fn avx512<$(const $t: usize)?>($($arg: $ty),*) {
                $body$(::<$t>)?($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            fn avx2<$(const $t: usize)?>($($arg: $ty),*) {
                $body$(::<$t>)?($($arg),*)
            }
            match isa {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: the CPU has AVX-512F (asserted by `floyd_warshall_with`).
                Isa::Avx512 => unsafe { avx512$(::<$t>)?($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above, AVX2.
                Isa::Avx2 => unsafe { avx2$(::<$t>)?($($arg),*) },
                _ => $body$(::<$t>)?($($arg),*),
            }
        }
    };
}

for_each_isa!(fn snapshot_tiles_isa<T> => snapshot_tiles(
    work: &Work, q0: usize, kb: usize, b: usize, rows: &[f32], sd: &mut [f32], sh: &mut [u32],
));
for_each_isa!(fn pivot_columns_isa => pivot_columns(
    work: &Work, j0: usize, kb: usize, b: usize, cols: &[f32], out: &mut [f32],
));
for_each_isa!(fn relax_columns_isa<T> => relax_columns(
    d: &mut [f32], h: &mut [u32], s: &[f32], sd: &[f32], sh: &[u32], m: usize, b: usize,
));

/// Distances and next hops of all pairs of `w` (`(source, destination)`, zero diagonal, no
/// NaN, no negative cycle): blocks of [`BLOCK`] steps (fewer on small graphs), the
/// CPU's best kernels, the current rayon pool.
pub fn floyd_warshall(w: &Mat<f32>) -> (Mat<f32>, Mat<u32>) {
    floyd_warshall_with(w, block_for(w.nrows()), Isa::best())
}

/// Steps per block for `n` nodes: [`BLOCK`], or fewer on small graphs, where phases 1–3 (about
/// `b³ + n · b²` a block against phase 4's `n² · b`) would cost as much as the relaxation itself
/// (at `n = 100`, `b = 64`: 1.05× of it; `b = 16`: 0.19×).
fn block_for(n: usize) -> usize {
    (n / 8).next_power_of_two().clamp(16, BLOCK)
}

/// [`floyd_warshall`] with a chosen block size (≥ 1) and instruction set; every choice gives
/// the same bits. Panics when `isa` is not available on this CPU.
pub fn floyd_warshall_with(w: &Mat<f32>, block: usize, isa: Isa) -> (Mat<f32>, Mat<u32>) {
    assert!(block >= 1, "a block holds at least one step");
    assert!(isa <= Isa::best(), "{isa:?} is not available on this CPU");
    match isa {
        Isa::Avx512 => close::<TILE_AVX512>(w, block, isa),
        Isa::Avx2 | Isa::Baseline => close::<TILE_NARROW>(w, block, isa),
    }
}

/// [`floyd_warshall_with`] in register tiles of `T` rows.
fn close<const T: usize>(w: &Mat<f32>, block: usize, isa: Isa) -> (Mat<f32>, Mat<u32>) {
    let n = w.nrows();
    let mut work = Work::new(w, T);
    let par = n >= PARALLEL_MIN_NODES && rayon::current_num_threads() > 1;
    let mut blk = Block::new(work.m, n, block);
    for kb in (0..n).step_by(block) {
        let ke = (kb + block).min(n);
        blk.diagonal(&work, kb, ke);
        blk.snapshots::<T>(&work, isa, par);
        blk.pivots(&work, isa, par);
        blk.relax::<T>(&mut work, isa, par);
    }
    work.into_mats()
}

/// The matrices being closed: column-major, each column padded to `m` rows (a whole number of
/// tiles) with unreachable rows.
struct Work {
    n: usize,
    m: usize,
    d: Vec<f32>,
    h: Vec<u32>,
}

impl Work {
    fn new(w: &Mat<f32>, tile: usize) -> Work {
        let n = w.nrows();
        let m = n.div_ceil(tile) * tile;
        let hops = initial_hops(w);
        let mut d = vec![INF; n * m];
        let mut h = vec![NO_HOP; n * m];
        for j in 0..n {
            for i in 0..n {
                d[j * m + i] = w[(i, j)];
                h[j * m + i] = hops[(i, j)];
            }
        }
        Work { n, m, d, h }
    }

    fn into_mats(self) -> (Mat<f32>, Mat<u32>) {
        let (n, m) = (self.n, self.m);
        (Mat::from_fn(n, n, |i, j| self.d[j * m + i]), Mat::from_fn(n, n, |i, j| self.h[j * m + i]))
    }
}

/// One block's recorded values.
struct Block {
    m: usize,
    n: usize,
    kb: usize,
    b: usize,
    /// `rows[t · b + c]`: `D[kb + t][kb + c]` at step `kb + t` (phase 1).
    rows: Vec<f32>,
    /// `cols[t · b + u]`: `D[kb + t][kb + u]` at step `kb + u`, for `u < t` (phase 1).
    cols: Vec<f32>,
    /// Snapshots, tile by tile (`T` rows): row `i`'s value at step `kb + t` is at
    /// `(i / T) · b · T + t · T + i % T`, so the kernel reads them in order (and
    /// 4,000-byte strides between steps would alias in L1) (phase 2).
    snap_d: Vec<f32>,
    snap_h: Vec<u32>,
    /// `pivots[j · b + t]`: `D[kb + t][j]` at step `kb + t` (phase 3).
    pivots: Vec<f32>,
}

impl Block {
    fn new(m: usize, n: usize, block: usize) -> Block {
        let b = block.min(n.max(1));
        Block {
            m,
            n,
            kb: 0,
            b,
            rows: vec![0.0; b * b],
            cols: vec![INF; b * b],
            snap_d: vec![0.0; m * b],
            snap_h: vec![0; m * b],
            pivots: vec![0.0; n * b],
        }
    }

    /// Phase 1: the textbook steps `kb..ke` on a copy of the diagonal block.
    fn diagonal(&mut self, work: &Work, kb: usize, ke: usize) {
        let (m, b) = (self.m, ke - kb);
        (self.kb, self.b) = (kb, b);
        // Row-major copy: g[u · b + c] = D[kb + u][kb + c].
        let mut g = vec![0.0f32; b * b];
        for c in 0..b {
            for u in 0..b {
                g[u * b + c] = work.d[(kb + c) * m + kb + u];
            }
        }
        self.rows.resize(b * b, 0.0);
        self.cols.resize(b * b, INF);
        for t in 0..b {
            self.rows[t * b..(t + 1) * b].copy_from_slice(&g[t * b..(t + 1) * b]);
            for u in t + 1..b {
                self.cols[u * b + t] = g[u * b + t];
            }
            let row = &self.rows[t * b..(t + 1) * b];
            for u in 0..b {
                let x = g[u * b + t];
                if x == INF {
                    continue;
                }
                for (gc, &r) in g[u * b..(u + 1) * b].iter_mut().zip(row) {
                    let y = x + r;
                    if y < *gc {
                        *gc = y;
                    }
                }
            }
        }
    }

    /// Phase 2: every row tile's snapshots.
    fn snapshots<const T: usize>(&mut self, work: &Work, isa: Isa, par: bool) {
        let (m, kb, b) = (self.m, self.kb, self.b);
        let rows = &self.rows;
        let len = b * T;
        let (sd, sh) = (&mut self.snap_d[..m * b], &mut self.snap_h[..m * b]);
        let tiles = |q0: usize, sd: &mut [f32], sh: &mut [u32]| {
            snapshot_tiles_isa::<T>(isa, work, q0, kb, b, rows, sd, sh)
        };
        if par {
            let chunk = PARALLEL_MIN_TILES * len;
            sd.par_chunks_mut(chunk)
                .zip(sh.par_chunks_mut(chunk))
                .enumerate()
                .for_each(|(c, (sd, sh))| tiles(c * PARALLEL_MIN_TILES, sd, sh));
        } else {
            tiles(0, sd, sh);
        }
    }

    /// Phase 3: every column's pivot values.
    fn pivots(&mut self, work: &Work, isa: Isa, par: bool) {
        let (kb, b, cols) = (self.kb, self.b, &self.cols);
        let columns = |j0: usize, out: &mut [f32]| pivot_columns_isa(isa, work, j0, kb, b, cols, out);
        let out = &mut self.pivots[..self.n * b];
        if par {
            out.par_chunks_mut(PARALLEL_MIN_COLUMNS * b)
                .enumerate()
                .for_each(|(c, out)| columns(c * PARALLEL_MIN_COLUMNS, out));
        } else {
            columns(0, out);
        }
    }

    /// Phase 4: the block's steps on every entry.
    fn relax<const T: usize>(&self, work: &mut Work, isa: Isa, par: bool) {
        let (m, b) = (self.m, self.b);
        let (sd, sh) = (&self.snap_d[..m * b], &self.snap_h[..m * b]);
        let pivots = &self.pivots[..self.n * b];
        let columns =
            |d: &mut [f32], h: &mut [u32], s: &[f32]| relax_columns_isa::<T>(isa, d, h, s, sd, sh, m, b);
        if par {
            let cols = PARALLEL_MIN_COLUMNS;
            work.d
                .par_chunks_mut(cols * m)
                .zip(work.h.par_chunks_mut(cols * m))
                .zip(pivots.par_chunks(cols * b))
                .for_each(|((d, h), s)| columns(d, h, s));
        } else {
            columns(&mut work.d, &mut work.h, pivots);
        }
    }
}

/// Phase 2 for the row tiles from `q0` on whose snapshots `sd`, `sh` hold.
#[inline(always)]
fn snapshot_tiles<const T: usize>(
    work: &Work,
    q0: usize,
    kb: usize,
    b: usize,
    rows: &[f32],
    sd: &mut [f32],
    sh: &mut [u32],
) {
    let len = b * T;
    for (dq, (sd, sh)) in sd.chunks_exact_mut(len).zip(sh.chunks_exact_mut(len)).enumerate() {
        snapshot_tile::<T>(work, (q0 + dq) * T, kb, b, rows, sd, sh);
    }
}

/// Phase 3 for the columns from `j0` on whose pivot values `out` holds (`b` per column), 16
/// columns a vector: `D[kb + t][j]` starts from its initial value and meets the steps
/// `u < t` in order, `cols[t · b + u] + D[kb + u][j]` at step `u` each, as in the textbook.
#[inline(always)]
fn pivot_columns(work: &Work, j0: usize, kb: usize, b: usize, cols: &[f32], out: &mut [f32]) {
    let m = work.m;
    // sv[t][c]: row kb + t of the group's column c (absent columns +∞, which never win).
    let mut sv = vec![[INF; LANES]; b];
    for (g, out) in out.chunks_mut(LANES * b).enumerate() {
        let (w, jg) = (out.len() / b, j0 + g * LANES);
        for (c, col) in work.d[jg * m..].chunks(m).take(w).enumerate() {
            for (t, row) in sv.iter_mut().enumerate() {
                row[c] = col[kb + t];
            }
        }
        for row in &mut sv {
            row[w..].fill(INF);
        }
        for t in 1..b {
            let (done, rest) = sv.split_at_mut(t);
            let mut acc = rest[0];
            for (&p, su) in cols[t * b..t * b + t].iter().zip(done.iter()) {
                for c in 0..LANES {
                    let x = p + su[c];
                    acc[c] = if x < acc[c] { x } else { acc[c] };
                }
            }
            rest[0] = acc;
        }
        for (c, s) in out.chunks_exact_mut(b).enumerate() {
            for (t, st) in s.iter_mut().enumerate() {
                *st = sv[t][c];
            }
        }
    }
}

/// Phase 2 for the tile of rows `r..r + T`: column `kb + t` at step `kb + t` for each `t`,
/// from its initial value and the earlier steps' snapshots (`sd`, `sh`, written here).
#[inline(always)]
fn snapshot_tile<const T: usize>(
    work: &Work,
    r: usize,
    kb: usize,
    b: usize,
    rows: &[f32],
    sd: &mut [f32],
    sh: &mut [u32],
) {
    let m = work.m;
    for t in 0..b {
        let at = (kb + t) * m + r;
        let mut vd: [f32; T] = work.d[at..at + T].try_into().expect("a tile");
        let mut vh: [u32; T] = work.h[at..at + T].try_into().expect("a tile");
        let (done_d, rest_d) = sd.split_at_mut(t * T);
        let (done_h, rest_h) = sh.split_at_mut(t * T);
        for (u, (pd, ph)) in done_d.chunks_exact(T).zip(done_h.chunks_exact(T)).enumerate() {
            let (pd, ph) = (pd.try_into().expect("a tile"), ph.try_into().expect("a tile"));
            relax_lanes(&mut vd, &mut vh, pd, ph, rows[u * b + t]);
        }
        rest_d[..T].copy_from_slice(&vd);
        rest_h[..T].copy_from_slice(&vh);
    }
}

/// Phase 4 on a run of whole columns (`d`, `h`: column-major, `m` rows each; `s`: their pivot
/// values, `b` per column): a row panel at a time, four columns at a time in register tiles.
#[inline(always)]
fn relax_columns<const T: usize>(
    d: &mut [f32],
    h: &mut [u32],
    s: &[f32],
    sd: &[f32],
    sh: &[u32],
    m: usize,
    b: usize,
) {
    let len = b * T;
    for p0 in (0..m).step_by(ROW_PANEL) {
        let p1 = (p0 + ROW_PANEL).min(m);
        for ((dg, hg), sg) in d.chunks_mut(COLS * m).zip(h.chunks_mut(COLS * m)).zip(s.chunks(COLS * b)) {
            for r in (p0..p1).step_by(T) {
                let q = r / T;
                let (tsd, tsh) = (&sd[q * len..(q + 1) * len], &sh[q * len..(q + 1) * len]);
                if sg.len() == COLS * b {
                    relax_tiles::<T>(dg, hg, m, r, tsd, tsh, sg, b);
                } else {
                    for ((dj, hj), sj) in dg.chunks_mut(m).zip(hg.chunks_mut(m)).zip(sg.chunks(b)) {
                        relax_tile::<T>(&mut dj[r..r + T], &mut hj[r..r + T], tsd, tsh, sj);
                    }
                }
            }
        }
    }
}

/// Rows `r..r + T` of `COLS` columns (`d`, `h`: `m` rows each) through every step of the
/// block, held in registers: `d[c][i] ← min(d[c][i], sd[t][i] + s[c][t])`, hops alike, with
/// `sd`, `sh` the tile's snapshots and `s` the columns' pivot values (`b` per column). `s = +∞`
/// needs no skip (the sum stays `+∞`, which never wins). One local array per column (not an
/// array of them), so that LLVM keeps each in registers.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn relax_tiles<const T: usize>(
    d: &mut [f32],
    h: &mut [u32],
    m: usize,
    r: usize,
    sd: &[f32],
    sh: &[u32],
    s: &[f32],
    b: usize,
) {
    let tile = |c: usize| -> ([f32; T], [u32; T]) {
        let at = c * m + r;
        (d[at..at + T].try_into().expect("a tile"), h[at..at + T].try_into().expect("a tile"))
    };
    let ((mut d0, mut h0), (mut d1, mut h1), (mut d2, mut h2), (mut d3, mut h3)) =
        (tile(0), tile(1), tile(2), tile(3));
    let (s0, s1, s2, s3) = (&s[..b], &s[b..2 * b], &s[2 * b..3 * b], &s[3 * b..4 * b]);
    let snaps = sd.chunks_exact(T).zip(sh.chunks_exact(T));
    for (((((sd, sh), &a0), &a1), &a2), &a3) in snaps.zip(s0).zip(s1).zip(s2).zip(s3) {
        let (sd, sh): (&[f32; T], &[u32; T]) =
            (sd.try_into().expect("a tile"), sh.try_into().expect("a tile"));
        relax_lanes(&mut d0, &mut h0, sd, sh, a0);
        relax_lanes(&mut d1, &mut h1, sd, sh, a1);
        relax_lanes(&mut d2, &mut h2, sd, sh, a2);
        relax_lanes(&mut d3, &mut h3, sd, sh, a3);
    }
    for (c, (dt, ht)) in [(d0, h0), (d1, h1), (d2, h2), (d3, h3)].iter().enumerate() {
        let at = c * m + r;
        d[at..at + T].copy_from_slice(dt);
        h[at..at + T].copy_from_slice(ht);
    }
}

/// [`relax_tiles`] for one column's tile (the columns left over from fours).
#[inline(always)]
fn relax_tile<const T: usize>(d: &mut [f32], h: &mut [u32], sd: &[f32], sh: &[u32], s: &[f32]) {
    let mut dt: [f32; T] = (&*d).try_into().expect("a tile");
    let mut ht: [u32; T] = (&*h).try_into().expect("a tile");
    for ((sd, sh), &a) in sd.chunks_exact(T).zip(sh.chunks_exact(T)).zip(s) {
        relax_lanes(&mut dt, &mut ht, sd.try_into().expect("a tile"), sh.try_into().expect("a tile"), a);
    }
    d.copy_from_slice(&dt);
    h.copy_from_slice(&ht);
}

/// One step on one tile: `d[i] ← min(d[i], sd[i] + s)`, `k`'s hop where that is strictly
/// shorter (strict, so zero-weight cycles never replace a hop).
#[inline(always)]
fn relax_lanes<const T: usize>(d: &mut [f32; T], h: &mut [u32; T], sd: &[f32; T], sh: &[u32; T], s: f32) {
    for i in 0..T {
        let x = sd[i] + s;
        // An all-ones mask where the path through k wins: LLVM vectorises these bit selects,
        // while `if better { sh[i] } else { h[i] }` stays scalar.
        let better = ((x < d[i]) as u32).wrapping_neg();
        d[i] = f32::from_bits((x.to_bits() & better) | (d[i].to_bits() & !better));
        h[i] = (sh[i] & better) | (h[i] & !better);
    }
}

/// The textbook loop over a row-major `n × n` matrix (`d[i * n + j]` is `i → j`, zero
/// diagonal), distances and next hops, strict improvement: the reference the blocked version
/// must equal bit for bit, and the baseline its benchmark runs beside it.
pub fn textbook(n: usize, d: &mut [f32], next: &mut [u32]) {
    assert_eq!((d.len(), next.len()), (n * n, n * n), "two n × n matrices");
    for k in 0..n {
        for i in 0..n {
            let dik = d[i * n + k];
            if dik == f32::INFINITY {
                continue;
            }
            let hik = next[i * n + k];
            for j in 0..n {
                let c = dik + d[k * n + j];
                if c < d[i * n + j] {
                    d[i * n + j] = c;
                    next[i * n + j] = hik;
                }
            }
        }
    }
}

/// The next hops before any step: `j` along an edge `i → j`, `i` on the diagonal, [`NO_HOP`]
/// where there is no edge.
pub fn initial_hops(w: &Mat<f32>) -> Mat<u32> {
    let n = w.nrows();
    Mat::from_fn(n, n, |i, j| {
        if i == j {
            i as u32
        } else if w[(i, j)].is_finite() {
            j as u32
        } else {
            NO_HOP
        }
    })
}

/// Mutable slices over every column of `m` (faer columns are contiguous).
pub(crate) fn columns_mut<T>(m: &mut Mat<T>) -> Vec<&mut [T]> {
    m.as_mut()
        .col_iter_mut()
        .map(|c| c.try_as_col_major_mut().expect("contiguous column").as_slice_mut())
        .collect()
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    const INF: f32 = f32::INFINITY;

    /// The textbook loop on `w`, as faer matrices.
    fn reference(w: &Mat<f32>) -> (Mat<f32>, Mat<u32>) {
        let n = w.nrows();
        let mut d: Vec<f32> = (0..n * n).map(|x| w[(x / n, x % n)]).collect();
        let hops = initial_hops(w);
        let mut h: Vec<u32> = (0..n * n).map(|x| hops[(x / n, x % n)]).collect();
        textbook(n, &mut d, &mut h);
        (Mat::from_fn(n, n, |i, j| d[i * n + j]), Mat::from_fn(n, n, |i, j| h[i * n + j]))
    }

    fn assert_bit_equal(got: &(Mat<f32>, Mat<u32>), want: &(Mat<f32>, Mat<u32>), what: &str) {
        let n = want.0.nrows();
        for i in 0..n {
            for j in 0..n {
                assert_eq!(got.0[(i, j)].to_bits(), want.0[(i, j)].to_bits(), "{what}: D[{i}][{j}]");
                assert_eq!(got.1[(i, j)], want.1[(i, j)], "{what}: next[{i}][{j}]");
            }
        }
    }

    /// Weights with a zero diagonal: a share missing, some `+0` and some `−0`, the rest real in
    /// [0, 10).
    fn weights(max_n: usize) -> impl Strategy<Value = Mat<f32>> {
        (1..=max_n).prop_flat_map(|n| {
            prop::collection::vec((0u8..10, 0.0f32..10.0), n * n).prop_map(move |cells| {
                Mat::from_fn(n, n, |i, j| match cells[i * n + j] {
                    _ if i == j => 0.0,
                    (0..=2, _) => INF,
                    (3, _) => -0.0,
                    (4, _) => 0.0,
                    (_, x) => x,
                })
            })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn every_block_size_and_kernel_equals_the_textbook_loop_bit_for_bit(
            w in weights(150),
            block in 1usize..80,
        ) {
            let want = reference(&w);
            for isa in Isa::available() {
                assert_bit_equal(&floyd_warshall_with(&w, block, isa), &want, &format!("{isa:?}, block {block}"));
            }
        }
    }

    #[test]
    fn large_graphs_with_full_tiles_and_row_panels_match_the_textbook_loop() {
        use rand::Rng as _;
        // Past one row panel (512 rows) and several blocks, with sparse and real weights.
        for (n, density) in [(700, 0.05), (600, 1.0)] {
            let mut r = crate::rng::rng(n as u64, 3);
            let w = Mat::from_fn(n, n, |i, j| match i == j {
                true => 0.0,
                false if r.random_bool(density) => r.random_range(0.0f32..100.0),
                false => INF,
            });
            let want = reference(&w);
            for isa in Isa::available() {
                assert_bit_equal(&floyd_warshall_with(&w, BLOCK, isa), &want, &format!("n {n}, {isa:?}"));
            }
            let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            assert_bit_equal(&pool(2).install(|| floyd_warshall(&w)), &want, "2 threads");
        }
    }

    #[test]
    fn off_panel_columns_keep_the_textbook_association() {
        // The control for the bit-equality tests. The path 0 → 2 → 3 → 5 has both inner nodes
        // in the block {2, 3} (block size 2). The textbook sums (a + b) + c: D[0][3] = a + b at
        // step 2, then D[0][5] at step 3. The classic blocked algorithm relaxes the off-panel
        // entry D[0][5] with the panel's values after the whole block, D[0][2] + D[2][5] =
        // a + (b + c), and those differ in f32, so a kernel that reassociated is caught.
        let (a, b, c) = (1.1f32, 2.2f32, 3.3f32);
        assert_ne!(((a + b) + c).to_bits(), (a + (b + c)).to_bits());
        let mut w = Mat::from_fn(6, 6, |i, j| if i == j { 0.0 } else { INF });
        (w[(0, 2)], w[(2, 3)], w[(3, 5)], w[(0, 5)]) = (a, b, c, 10.0);
        let want = reference(&w);
        assert_eq!(want.0[(0, 5)].to_bits(), ((a + b) + c).to_bits(), "the textbook's association");
        for isa in Isa::available() {
            let got = floyd_warshall_with(&w, 2, isa);
            assert_bit_equal(&got, &want, &format!("{isa:?}"));
            assert_eq!((got.1[(0, 5)], got.1[(2, 5)], got.1[(3, 5)]), (2, 3, 5));
        }
    }
}
