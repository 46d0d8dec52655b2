//! Exact all-pairs shortest paths with next hops: Floyd–Warshall blocked over `k` so that each
//! matrix entry is loaded once per block of steps instead of once per step, and bit-identical
//! to the textbook k-outer loop.
//!
//! The textbook loop is memory-bound beyond a few hundred nodes: every step `k` streams the
//! whole distance and next-hop matrices (8 MB at 1,000 nodes) through the cache. The classic
//! blocked algorithm (Venkataraman et al., 2003) fixes that, but relaxes the off-panel tiles
//! with the panel's values *after* the whole block, which sums other path splits and so can
//! differ from the textbook loop in the last bit. This one keeps the textbook's operands:
//!
//! - Step `k` updates `D[i][j] ← min(D[i][j], D[i][k] + D[k][j])` with `D[i][k]` and
//!   `D[k][j]` as they stand after step `k − 1`.
//! - For a block `K = kb..ke`, the panel columns `j ∈ K` only ever read panel columns, so they
//!   run the textbook steps `k ∈ K` among themselves first, and column `k` is recorded as it
//!   stands at step `k` (a *snapshot*: `D[·][k]` and its next hops).
//! - Every other column `j` then runs the steps `k ∈ K` in order on its own: its rows in `K`
//!   first, which yield `D[k][j]` at step `k` (the column's own entry at that moment), then its
//!   other rows against the snapshots. The same sums meet the same comparisons, so distances
//!   and next hops equal the textbook loop's to the bit (property-tested).
//!
//! Off-panel work runs in register tiles of `TILE` rows that stay in registers for the whole
//! block, over row panels whose snapshots stay in L2, compiled for AVX-512 and AVX2 and picked
//! at run time (the workspace builds for the x86-64 baseline, SSE2). Columns are independent
//! within a block, so they are split across the rayon pool.
//!
//! Hand-written because no maintained crate offers a min-plus closure with next hops; the
//! loops are plain Rust that LLVM vectorises, the only `unsafe` is calling the AVX variants
//! after checking the CPU has them.
use faer::Mat;
use rayon::prelude::*;

/// The next-hop entry for "no path".
pub const NO_HOP: u32 = u32::MAX;

/// Steps per block: 64 columns of snapshots (distance and hop) for 512 rows are 256 KiB.
pub const BLOCK: usize = 64;

/// Rows of one register tile: two 16-lane AVX-512 vectors of distances and two of hops.
const TILE: usize = 32;

/// Columns the tile kernel relaxes together, so that each snapshot load serves this many
/// columns: `COLS × TILE` distances and hops stay in registers (16 of the 32 AVX-512 ones).
/// [`relax_tiles`] is written out for exactly four.
const COLS: usize = 4;

/// Rows of one row panel: their snapshots for one block, `ROW_PANEL × BLOCK × 8` bytes, stay in L2.
const ROW_PANEL: usize = 512;

/// Below this many nodes a block's columns are too little work to split across threads.
const PARALLEL_MIN_NODES: usize = 192;

/// Columns one rayon task relaxes at least.
const PARALLEL_MIN_COLUMNS: usize = 16;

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

/// Distances and next hops of all pairs of `w` (`(source, destination)`, zero diagonal, no
/// NaN): blocks of [`BLOCK`] steps, the CPU's best kernels, the current rayon pool.
pub fn floyd_warshall(w: &Mat<f32>) -> (Mat<f32>, Mat<u32>) {
    floyd_warshall_with(w, BLOCK, Isa::best())
}

/// [`floyd_warshall`] with a chosen block size (≥ 1) and instruction set; every choice gives
/// the same bits. Panics when `isa` is not available on this CPU.
pub fn floyd_warshall_with(w: &Mat<f32>, block: usize, isa: Isa) -> (Mat<f32>, Mat<u32>) {
    assert!(block >= 1, "a block holds at least one step");
    assert!(isa <= Isa::best(), "{isa:?} is not available on this CPU");
    let n = w.nrows();
    let mut dist = w.clone();
    let mut next = initial_hops(w);
    let par = n >= PARALLEL_MIN_NODES && rayon::current_num_threads() > 1;
    let mut snaps = Snapshots::new(n, block);
    {
        let mut dcols = columns_mut(&mut dist);
        let mut hcols = columns_mut(&mut next);
        for kb in (0..n).step_by(block) {
            let ke = (kb + block).min(n);
            snaps.start(kb, ke);
            dispatch_panel(isa, &mut dcols[kb..ke], &mut hcols[kb..ke], &mut snaps);
            let (dl, dr) = dcols.split_at_mut(kb);
            let (hl, hr) = hcols.split_at_mut(kb);
            let (dr, hr) = (&mut dr[ke - kb..], &mut hr[ke - kb..]);
            let snaps = &snaps;
            for (d, h) in [(dl, hl), (dr, hr)] {
                if par {
                    d.par_chunks_mut(PARALLEL_MIN_COLUMNS)
                        .zip(h.par_chunks_mut(PARALLEL_MIN_COLUMNS))
                        .for_each(|(d, h)| dispatch_off_panel(isa, d, h, snaps));
                } else {
                    dispatch_off_panel(isa, d, h, snaps);
                }
            }
        }
    }
    (dist, next)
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

/// One block's snapshots: for each step `kb + t`, column `kb + t` (distances and next hops) as
/// it stood at that step. Laid out tile by tile, so that the tile kernel reads them in order:
/// row `i`'s value at step `t` is at `(i / TILE) · b · TILE + t · TILE + i % TILE`, `b` the
/// block's length (and 4,000-byte strides between steps would alias in L1).
struct Snapshots {
    kb: usize,
    ke: usize,
    n: usize,
    d: Vec<f32>,
    h: Vec<u32>,
    /// Column `k` while it is recorded (the panel relaxes against it, and it is one of them).
    col_d: Vec<f32>,
    col_h: Vec<u32>,
}

impl Snapshots {
    fn new(n: usize, block: usize) -> Self {
        let len = n.div_ceil(TILE) * block.min(n) * TILE;
        Snapshots {
            kb: 0,
            ke: 0,
            n,
            d: vec![0.0; len],
            h: vec![0; len],
            col_d: vec![0.0; n],
            col_h: vec![0; n],
        }
    }

    /// Begin the block of steps `kb..ke`.
    fn start(&mut self, kb: usize, ke: usize) {
        (self.kb, self.ke) = (kb, ke);
    }

    fn steps(&self) -> usize {
        self.ke - self.kb
    }

    /// Record column `k = kb + t` (`col_d`, `col_h` hold it) as step `t`'s snapshot.
    fn record(&mut self, t: usize) {
        let b = self.steps();

        for (q, (cd, ch)) in self.col_d.chunks(TILE).zip(self.col_h.chunks(TILE)).enumerate() {
            let at = q * b * TILE + t * TILE;
            self.d[at..at + cd.len()].copy_from_slice(cd);
            self.h[at..at + ch.len()].copy_from_slice(ch);
        }
    }

    /// Tile `q`'s snapshots, `b · TILE` values: step `t`'s are at `t · TILE..`.
    fn tile(&self, q: usize) -> (&[f32], &[u32]) {
        let len = self.steps() * TILE;
        (&self.d[q * len..(q + 1) * len], &self.h[q * len..(q + 1) * len])
    }
}

// The AVX variants are the generic code compiled with wider vectors; they are called only
// after `Isa::best()` found the features (asserted in `floyd_warshall_with`).
fn dispatch_panel(isa: Isa, d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &mut Snapshots) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX-512F (checked by the caller's assertion).
        Isa::Avx512 => unsafe { panel_avx512(d, h, snaps) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked by the caller's assertion).
        Isa::Avx2 => unsafe { panel_avx2(d, h, snaps) },
        _ => panel(d, h, snaps),
    }
}

fn dispatch_off_panel(isa: Isa, d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &Snapshots) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `dispatch_panel`.
        Isa::Avx512 => unsafe { off_panel_avx512(d, h, snaps) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `dispatch_panel`.
        Isa::Avx2 => unsafe { off_panel_avx2(d, h, snaps) },
        _ => off_panel(d, h, snaps),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn panel_avx512(d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &mut Snapshots) {
    panel(d, h, snaps)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn panel_avx2(d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &mut Snapshots) {
    panel(d, h, snaps)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn off_panel_avx512(d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &Snapshots) {
    off_panel(d, h, snaps)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn off_panel_avx2(d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &Snapshots) {
    off_panel(d, h, snaps)
}

/// The textbook steps `kb..ke` on the panel columns `kb..ke` (`d[c − kb]` is column `c`),
/// recording each step's column `k` before it is used.
#[inline(always)]
fn panel(d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &mut Snapshots) {
    let kb = snaps.kb;
    for t in 0..snaps.steps() {
        let k = kb + t;
        snaps.col_d.copy_from_slice(d[t]);
        snaps.col_h.copy_from_slice(h[t]);
        snaps.record(t);
        for (dc, hc) in d.iter_mut().zip(h.iter_mut()) {
            let s = dc[k];
            relax(dc, hc, &snaps.col_d, &snaps.col_h, s);
        }
    }
}

/// The parts of row tile `q` in `lo..hi`, as `(first row, end row)`.
fn tile_part(q: usize, lo: usize, hi: usize) -> (usize, usize) {
    ((q * TILE).max(lo), ((q + 1) * TILE).min(hi))
}

/// Steps `kb..ke` on columns outside the panel: each column's panel rows first (they give
/// `D[k][j]` at step `k`), then its other rows, a row panel at a time, against the snapshots.
#[inline(always)]
fn off_panel(d: &mut [&mut [f32]], h: &mut [&mut [u32]], snaps: &Snapshots) {
    let (kb, ke, n, b) = (snaps.kb, snaps.ke, snaps.n, snaps.steps());
    let (k_first, k_last) = (kb / TILE, (ke - 1) / TILE);
    // D[k][j] at step k for each column of this chunk, `b` per column.
    let mut at_step = vec![f32::INFINITY; b * d.len()];
    for ((dj, hj), s) in d.iter_mut().zip(h.iter_mut()).zip(at_step.chunks_exact_mut(b)) {
        for t in 0..b {
            s[t] = dj[kb + t];
            for q in k_first..=k_last {
                let (r, e) = tile_part(q, kb, ke);
                let (sd, sh) = snaps.tile(q);
                let at = t * TILE + r - q * TILE;
                relax(&mut dj[r..e], &mut hj[r..e], &sd[at..at + e - r], &sh[at..at + e - r], s[t]);
            }
        }
    }
    let tiles = n.div_ceil(TILE);
    for q0 in (0..tiles).step_by(ROW_PANEL / TILE) {
        let q1 = (q0 + ROW_PANEL / TILE).min(tiles);
        for ((dg, hg), sg) in d.chunks_mut(COLS).zip(h.chunks_mut(COLS)).zip(at_step.chunks(COLS * b)) {
            for q in q0..q1 {
                let (sd, sh) = snaps.tile(q);
                for (lo, hi) in [(0, kb), (ke, n)] {
                    let (r, e) = tile_part(q, lo, hi);
                    if r >= e {
                        continue;
                    }
                    if e - r == TILE && dg.len() == COLS {
                        relax_tiles(dg, hg, r, sd, sh, sg, b);
                        continue;
                    }
                    let off = r - q * TILE;
                    for ((dj, hj), s) in dg.iter_mut().zip(hg.iter_mut()).zip(sg.chunks_exact(b)) {
                        for (t, &st) in s.iter().enumerate() {
                            let at = t * TILE + off;
                            relax(&mut dj[r..e], &mut hj[r..e], &sd[at..at + e - r], &sh[at..at + e - r], st);
                        }
                    }
                }
            }
        }
    }
}

/// Rows `r..r + TILE` of `COLS` columns through every step of the block, held in registers:
/// `d[c][i] ← min(d[c][i], sd[t][i] + s[c][t])`, hops alike, with `sd`, `sh` the tile's
/// snapshots and `s` the columns' `D[k][j]` at each step (`b` per column). A min-plus rank-1
/// update per step, as a matrix-multiply kernel does it; `s = +∞` needs no skip (the sum
/// stays `+∞`, which never wins). One local array per column (not an array of them), so that
/// LLVM keeps each in registers.
#[inline(always)]
fn relax_tiles(
    d: &mut [&mut [f32]],
    h: &mut [&mut [u32]],
    r: usize,
    sd: &[f32],
    sh: &[u32],
    s: &[f32],
    b: usize,
) {
    let tile = |c: usize| -> ([f32; TILE], [u32; TILE]) {
        (d[c][r..r + TILE].try_into().expect("a tile"), h[c][r..r + TILE].try_into().expect("a tile"))
    };
    let ((mut d0, mut h0), (mut d1, mut h1), (mut d2, mut h2), (mut d3, mut h3)) =
        (tile(0), tile(1), tile(2), tile(3));
    let (s0, s1, s2, s3) = (&s[..b], &s[b..2 * b], &s[2 * b..3 * b], &s[3 * b..4 * b]);
    let snaps = sd.chunks_exact(TILE).zip(sh.chunks_exact(TILE));
    for (((((sd, sh), &a0), &a1), &a2), &a3) in snaps.zip(s0).zip(s1).zip(s2).zip(s3) {
        let (sd, sh): (&[f32; TILE], &[u32; TILE]) =
            (sd.try_into().expect("a tile"), sh.try_into().expect("a tile"));
        relax_lanes(&mut d0, &mut h0, sd, sh, a0);
        relax_lanes(&mut d1, &mut h1, sd, sh, a1);
        relax_lanes(&mut d2, &mut h2, sd, sh, a2);
        relax_lanes(&mut d3, &mut h3, sd, sh, a3);
    }
    for (c, (dt, ht)) in [(d0, h0), (d1, h1), (d2, h2), (d3, h3)].iter().enumerate() {
        d[c][r..r + TILE].copy_from_slice(dt);
        h[c][r..r + TILE].copy_from_slice(ht);
    }
}

/// One step on one tile: `d[i] ← min(d[i], sd[i] + s)`, `k`'s hop where that is strictly shorter.
#[inline(always)]
fn relax_lanes(d: &mut [f32; TILE], h: &mut [u32; TILE], sd: &[f32; TILE], sh: &[u32; TILE], s: f32) {
    for i in 0..TILE {
        let x = sd[i] + s;
        let better = ((x < d[i]) as u32).wrapping_neg();
        d[i] = f32::from_bits((x.to_bits() & better) | (d[i].to_bits() & !better));
        h[i] = (sh[i] & better) | (h[i] & !better);
    }
}

/// One step on one column slice: `dj[i] ← min(dj[i], dk[i] + s)` with `s = D[k][j]`, taking
/// `k`'s next hop where the path through `k` is strictly shorter (strict, so zero-weight cycles
/// never replace a hop).
#[inline(always)]
fn relax(dj: &mut [f32], hj: &mut [u32], dk: &[f32], hk: &[u32], s: f32) {
    if s == f32::INFINITY {
        return;
    }
    let m = dj.len();
    let (hj, dk, hk) = (&mut hj[..m], &dk[..m], &hk[..m]);
    for i in 0..m {
        let c = dk[i] + s;
        let d = dj[i];
        // An all-ones mask where the path through k wins: LLVM vectorises these bit selects,
        // while `if better { hk[i] } else { hj[i] }` stays scalar.
        let better = ((c < d) as u32).wrapping_neg();
        dj[i] = f32::from_bits((c.to_bits() & better) | (d.to_bits() & !better));
        hj[i] = (hk[i] & better) | (hj[i] & !better);
    }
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

    /// Weights with a zero diagonal: a share missing, some zero, the rest real in [0, 10).
    fn weights(max_n: usize) -> impl Strategy<Value = Mat<f32>> {
        (1..=max_n).prop_flat_map(|n| {
            prop::collection::vec((0u8..10, 0.0f32..10.0), n * n).prop_map(move |cells| {
                Mat::from_fn(n, n, |i, j| match cells[i * n + j] {
                    _ if i == j => 0.0,
                    (0..=3, _) => INF,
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
