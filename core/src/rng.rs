//! The one random-number generator type used everywhere: seedable, portable across platforms,
//! and serialisable so checkpoints can restore it exactly.
use rand::SeedableRng;

/// The project's RNG: ChaCha8 is fast, reproducible across platforms and has a serde form.
pub type Rng = rand_chacha::ChaCha8Rng;

/// An RNG for `seed`, separated into independent streams by `stream` (e.g. env vs. sampler),
/// so adding draws to one component never shifts another's sequence.
pub fn rng(seed: u64, stream: u64) -> Rng {
    let mut r = Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}
