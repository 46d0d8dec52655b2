//! Multi-layer perceptrons: linear layers with ReLU between them.
use std::cell::RefCell;

use tch::{Kind, Tensor, nn};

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

/// The linear layers of an [`mlp`] (weights and biases, shared with its `VarStore`), for a
/// forward pass in another precision.
#[derive(Debug)]
pub struct Layers(Vec<(Tensor, Tensor)>);

impl Layers {
    /// The `layers` linear layers `l0`, `l1`, … of the MLP built on `vs.root()`.
    pub fn of(vs: &nn::VarStore, layers: usize) -> Result<Layers> {
        let vars = vs.variables();
        let get = |name: String| {
            vars.get(&name)
                .map(Tensor::shallow_clone)
                .ok_or_else(|| Error::input(format!("the network has no `{name}`")))
        };
        (0..layers)
            .map(|i| Ok((get(format!("l{i}.weight"))?, get(format!("l{i}.bias"))?)))
            .collect::<Result<_>>()
            .map(Layers)
    }

    /// The MLP's forward pass with its matrix products in bfloat16: the input and each layer's
    /// weight and bias are cast (casts are differentiable, so gradients reach the `f32` weights
    /// in `f32`), the ReLUs run on bfloat16 and the output comes back as `f32`. Mixed precision
    /// as PyTorch's CPU autocast does it, which tch does not reach (its `autocast` is CUDA's).
    pub fn forward_bf16(&self, x: &Tensor) -> Tensor {
        let mut h = x.to_kind(Kind::BFloat16);
        for (i, (w, b)) in self.0.iter().enumerate() {
            h = h.linear(&w.to_kind(Kind::BFloat16), Some(b.to_kind(Kind::BFloat16)));
            if i + 1 < self.0.len() {
                h = h.relu();
            }
        }
        h.to_kind(Kind::Float)
    }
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
