//! Multi-layer perceptrons: linear layers with ReLU between them.
use std::cell::RefCell;

use tch::nn;

use crate::error::{Error, Result};

/// An MLP `input → hidden[0] → … → output` with ReLU after every hidden layer and a linear
/// output, its layers named `l0`, `l1`, … under `path`.
pub fn mlp(path: &nn::Path, input: i64, hidden: &[i64], output: i64) -> nn::Sequential {
    let mut seq = nn::seq();
    let mut width = input;
    for (i, h) in hidden.iter().enumerate() {
        seq = seq.add(nn::linear(path / format!("l{i}"), width, *h, Default::default())).add_fn(|x| x.relu());
        width = *h;
    }
    seq.add(nn::linear(path / format!("l{}", hidden.len()), width, output, Default::default()))
}

/// bfloat16 copies of a learner's networks for the planner's distance calls, made on first use
/// and dropped whenever the weights change, so a map refresh or a step never pays for the copy
/// more than once per update.
#[derive(Default)]
pub struct Bf16Copies {
    nets: RefCell<Option<Vec<(nn::VarStore, nn::Sequential)>>>,
}

impl Bf16Copies {
    /// Forget the copies: call after every change of the source weights.
    pub fn invalidate(&mut self) {
        *self.nets.get_mut() = None;
    }

    /// Run `f` on the copies, making them first with `make` (one `(vs, net)` per network) if
    /// there are none.
    pub fn with<R>(
        &self,
        make: impl FnOnce() -> Result<Vec<(nn::VarStore, nn::Sequential)>>,
        f: impl FnOnce(&[&nn::Sequential]) -> R,
    ) -> Result<R> {
        let mut nets = self.nets.borrow_mut();
        if nets.is_none() {
            *nets = Some(make()?);
        }
        let seqs: Vec<&nn::Sequential> = nets.iter().flatten().map(|(_, s)| s).collect();
        Ok(f(&seqs))
    }
}

/// A bfloat16 copy of the MLP `mlp(src.root(), input, hidden, output)` with `src`'s weights.
pub fn bf16_copy(
    src: &nn::VarStore,
    input: i64,
    hidden: &[i64],
    output: i64,
) -> Result<(nn::VarStore, nn::Sequential)> {
    let mut vs = nn::VarStore::new(src.device());
    let net = mlp(&vs.root(), input, hidden, output);
    vs.copy(src).map_err(|e| Error::caused("copying a network to bfloat16", e))?;
    vs.bfloat16();
    vs.freeze();
    Ok((vs, net))
}
