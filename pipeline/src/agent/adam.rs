//! Adam whose state lives in plain tensors, so a checkpoint can save and restore it exactly.
//!
//! Written by hand because tch's optimiser wraps libtorch's C++ optimiser without exposing its
//! state (moments, step count) for saving: a resumed run would restart Adam from zero and no
//! longer equal an uninterrupted one. The update is PyTorch's `Adam` (no weight decay,
//! no amsgrad), operation for operation.
use std::collections::BTreeMap;

use std::path::Path;

use tch::{Kind, Tensor};

use crate::error::{Error, Result};

/// The parameters and state of an [`Adam`] at one moment (see [`Adam::snapshot`]).
#[derive(Debug)]
pub struct AdamSnapshot {
    params: Vec<Tensor>,
    exp_avg: Vec<Tensor>,
    exp_avg_sq: Vec<Tensor>,
    step: u64,
}

/// Adam over a fixed list of parameters.
#[derive(Debug)]
pub struct Adam {
    params: Vec<Tensor>,
    exp_avg: Vec<Tensor>,
    exp_avg_sq: Vec<Tensor>,
    step: u64,
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator guard.
    pub eps: f64,
    /// Largest global gradient norm: above it, every gradient is scaled by
    /// `max_grad_norm / (norm + 1e-6)` before the step, as PyTorch's `clip_grad_norm_` (0 = off).
    pub max_grad_norm: f64,
}

impl Adam {
    /// Adam over `params` (typically `VarStore::trainable_variables()`), PyTorch's defaults
    /// for the betas and ε.
    pub fn new(params: Vec<Tensor>, lr: f64) -> Self {
        let zeros = |p: &Tensor| p.zeros_like().set_requires_grad(false);
        let exp_avg = params.iter().map(zeros).collect();
        let exp_avg_sq = params.iter().map(zeros).collect();
        Adam {
            params,
            exp_avg,
            exp_avg_sq,
            step: 0,
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            max_grad_norm: 0.0,
        }
    }

    /// Clear the gradients of every parameter.
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.zero_grad();
        }
    }

    /// Backpropagate `loss` and take one step.
    pub fn backward_step(&mut self, loss: &Tensor) {
        self.zero_grad();
        loss.backward();
        self.step();
    }

    /// One Adam step from the gradients in place.
    pub fn step(&mut self) {
        self.step += 1;
        let t = self.step as i32;
        let bias1 = 1.0 - self.beta1.powi(t);
        let bias2_sqrt = (1.0 - self.beta2.powi(t)).sqrt();
        let step_size = self.lr / bias1;
        tch::no_grad(|| {
            self.clip_grad_norm();
            for ((p, m), v) in self.params.iter_mut().zip(&mut self.exp_avg).zip(&mut self.exp_avg_sq) {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let _ = m.lerp_(&g, 1.0 - self.beta1);
                let _ = v.lerp_(&(&g * &g), 1.0 - self.beta2);
                let denom = v.sqrt() / bias2_sqrt + self.eps;
                let _ = p.f_sub_(&(&*m / denom * step_size)).expect("adam parameter update");
            }
        });
    }

    /// Scale the gradients down to a global norm of `max_grad_norm` where they exceed it.
    fn clip_grad_norm(&self) {
        if self.max_grad_norm <= 0.0 {
            return;
        }
        let grads: Vec<Tensor> = self.params.iter().map(Tensor::grad).filter(Tensor::defined).collect();
        if grads.is_empty() {
            return;
        }
        let norms: Vec<Tensor> = grads.iter().map(|g| g.norm()).collect();
        let total = Tensor::stack(&norms, 0).norm().double_value(&[]);
        let coef = self.max_grad_norm / (total + 1e-6);
        if coef < 1.0 {
            for mut g in grads {
                let _ = g.f_mul_scalar_(coef).expect("scaling a gradient");
            }
        }
    }

    /// A deep copy of the parameters and the state, for [`restore`](Self::restore): an update
    /// that turns out to fail after this optimiser stepped can be taken back exactly.
    pub fn snapshot(&self) -> AdamSnapshot {
        let copy = |ts: &[Tensor]| tch::no_grad(|| ts.iter().map(Tensor::copy).collect());
        AdamSnapshot {
            params: copy(&self.params),
            exp_avg: copy(&self.exp_avg),
            exp_avg_sq: copy(&self.exp_avg_sq),
            step: self.step,
        }
    }

    /// Put the parameters and the state back as they were at `snapshot`.
    pub fn restore(&mut self, snapshot: &AdamSnapshot) {
        tch::no_grad(|| {
            for (now, then) in [
                (&mut self.params, &snapshot.params),
                (&mut self.exp_avg, &snapshot.exp_avg),
                (&mut self.exp_avg_sq, &snapshot.exp_avg_sq),
            ] {
                for (t, s) in now.iter_mut().zip(then) {
                    t.copy_(s);
                }
            }
        });
        self.step = snapshot.step;
    }

    /// Number of steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The state as named tensors (`m.<i>`, `v.<i>`, `step`), for a checkpoint.
    pub fn state(&self) -> BTreeMap<String, Tensor> {
        let mut out = BTreeMap::new();
        for (i, (m, v)) in self.exp_avg.iter().zip(&self.exp_avg_sq).enumerate() {
            out.insert(format!("m.{i}"), m.shallow_clone());
            out.insert(format!("v.{i}"), v.shallow_clone());
        }
        out.insert("step".into(), Tensor::from_slice(&[self.step as i64]));
        out
    }

    /// Restore a state saved by [`Adam::state`] (read from checkpoint file `file`); a missing
    /// or misshapen entry is a bad table ([`Error::Table`]) naming it.
    pub fn load_state(&mut self, state: &BTreeMap<String, Tensor>, file: &Path) -> Result<()> {
        let fetch = |key: &str, like: &Tensor| -> Result<Tensor> {
            let t =
                state.get(key).ok_or_else(|| Error::table(file, format!("optimiser state lacks `{key}`")))?;
            if t.size() != like.size() {
                return Err(Error::table(
                    file,
                    format!("optimiser state `{key}` has shape {:?}, expected {:?}", t.size(), like.size()),
                ));
            }
            Ok(t.to_kind(Kind::Float).to_device(like.device()))
        };
        for i in 0..self.params.len() {
            let m = fetch(&format!("m.{i}"), &self.exp_avg[i])?;
            let v = fetch(&format!("v.{i}"), &self.exp_avg_sq[i])?;
            tch::no_grad(|| {
                self.exp_avg[i].copy_(&m);
                self.exp_avg_sq[i].copy_(&v);
            });
        }
        let step = state.get("step").ok_or_else(|| Error::table(file, "optimiser state lacks `step`"))?;
        self.step = step.int64_value(&[0]).max(0) as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A parameter of `n` entries at 1.0, its Adam at `lr`, and a loss whose gradient is `g`
    /// per entry: `g · sum(p)`.
    fn one_param(n: i64, lr: f64) -> (Tensor, Adam) {
        let p = Tensor::ones([n], (Kind::Float, tch::Device::Cpu)).set_requires_grad(true);
        (p.shallow_clone(), Adam::new(vec![p], lr))
    }

    fn step(p: &Tensor, adam: &mut Adam, g: f64) {
        adam.backward_step(&(p.sum(Kind::Float) * g));
    }

    #[test]
    fn steps_follow_the_bias_corrected_moments_by_hand() {
        // A constant gradient: m̂ = g and v̂ = g² exactly after bias correction, so every step
        // moves lr · g / (|g| + ε) = lr (to ε) whatever g's size.
        for g in [0.5, 20.0] {
            let (p, mut adam) = one_param(3, 0.1);
            for k in 1..=4 {
                step(&p, &mut adam, g);
                let want = 1.0 - 0.1 * k as f64;
                let got = p.double_value(&[0]);
                assert!((got - want).abs() < 1e-6, "g {g} step {k}: {got} vs {want}");
            }
            assert_eq!(adam.steps(), 4);
        }
        // A gradient that flips sign: step 1 (g = 1) moves −lr; at step 2 (g = −1), by hand,
        // m₂ = 0.9·0.1 − 0.1 = −0.01 and v₂ = 0.999·0.001 + 0.001 = 0.001999, so
        // m̂ = −0.01/0.19 and v̂ = 1: the move is +lr·0.01/0.19.
        let (p, mut adam) = one_param(1, 0.1);
        step(&p, &mut adam, 1.0);
        step(&p, &mut adam, -1.0);
        let want = 1.0 - 0.1 + 0.1 * (0.01 / 0.19);
        assert!((p.double_value(&[0]) - want).abs() < 1e-6, "{} vs {want}", p.double_value(&[0]));
    }

    #[test]
    fn gradients_above_the_norm_bound_are_scaled_down_to_it_first() {
        // Adam ignores a constant scale of every gradient, so the clip shows across steps
        // whose norms differ: a small step (norm 0.5·√4 = 1, kept) then a large one
        // (norm 40·2 = 80, scaled to 1). An unclipped Adam fed the scaled second gradient by
        // hand must land on the same parameters, and one fed the raw gradient elsewhere.
        let run = |clip: f64, second: f64| {
            let (p, mut adam) = one_param(4, 0.1);
            adam.max_grad_norm = clip;
            step(&p, &mut adam, 0.5);
            step(&p, &mut adam, second);
            Vec::<f32>::try_from(&p).unwrap()
        };
        let clipped = run(1.0, 40.0);
        let by_hand = run(0.0, 40.0 / (80.0 + 1e-6));
        let raw = run(0.0, 40.0);
        for (c, h) in clipped.iter().zip(&by_hand) {
            assert!((c - h).abs() < 1e-6, "{clipped:?} vs {by_hand:?}");
        }
        assert!((clipped[0] - raw[0]).abs() > 1e-3, "the control: the raw gradient moves otherwise");
        // Under the bound nothing changes.
        assert_eq!(run(100.0, 40.0), raw);
    }

    #[test]
    fn a_saved_state_continues_exactly_and_a_snapshot_takes_a_step_back() {
        let (p, mut adam) = one_param(2, 0.05);
        for g in [0.3, -1.2, 0.7] {
            step(&p, &mut adam, g);
        }
        // Continue one optimiser, and a second one loaded from the first's state.
        let (mut q, mut loaded) = one_param(2, 0.05);
        tch::no_grad(|| q.copy_(&p));
        loaded.load_state(&adam.state(), Path::new("test.pt")).unwrap();
        let before = adam.snapshot();
        step(&p, &mut adam, 2.0);
        step(&q, &mut loaded, 2.0);
        assert_eq!(Vec::<f32>::try_from(&p).unwrap(), Vec::<f32>::try_from(&q).unwrap());
        assert_eq!(loaded.steps(), 4);
        // Back to before that step: the same step again gives the same parameters.
        let after = Vec::<f32>::try_from(&p).unwrap();
        adam.restore(&before);
        assert_eq!(adam.steps(), 3);
        step(&p, &mut adam, 2.0);
        assert_eq!(Vec::<f32>::try_from(&p).unwrap(), after);
        // A state missing a moment is a bad table naming it.
        let mut partial = adam.state();
        partial.remove("v.0");
        let err = loaded.load_state(&partial, Path::new("ckpt/agent.pt")).unwrap_err();
        assert!(matches!(err, Error::Table { .. }) && err.to_string().contains("`v.0`"), "{err}");
    }
}
