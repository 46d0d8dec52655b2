//! Multi-layer perceptrons: linear layers with ReLU between them.
use tch::nn;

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
