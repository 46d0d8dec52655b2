//! Running mean / standard deviation normaliser for network inputs (as in HER's DDPG).
use serde::{Deserialize, Serialize};

/// Per-dimension running statistics; `normalize` maps `x` to `clip((x − mean) / std)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
    count: f64,
    /// Bound on the normalised values, `[−clip, clip]`.
    pub clip: f32,
    /// Floor on the standard deviation, so constant inputs do not blow up.
    pub min_std: f32,
    mean: Vec<f32>,
    std: Vec<f32>,
}

impl Normalizer {
    /// A normaliser for `dim`-wide rows that starts as the identity (mean 0, std 1).
    pub fn new(dim: usize, clip: f32) -> Self {
        Normalizer {
            sum: vec![0.0; dim],
            sum_sq: vec![0.0; dim],
            count: 0.0,
            clip,
            min_std: 1e-2,
            mean: vec![0.0; dim],
            std: vec![1.0; dim],
        }
    }

    /// Row width.
    pub fn dim(&self) -> usize {
        self.sum.len()
    }

    /// Add `rows` (row-major, `dim` wide) to the statistics and refresh mean and std.
    pub fn update(&mut self, rows: &[f32]) {
        let d = self.dim();
        for row in rows.chunks_exact(d) {
            for ((s, q), x) in self.sum.iter_mut().zip(&mut self.sum_sq).zip(row) {
                *s += *x as f64;
                *q += (*x as f64) * (*x as f64);
            }
            self.count += 1.0;
        }
        if self.count > 0.0 {
            for i in 0..d {
                let mean = self.sum[i] / self.count;
                let var = (self.sum_sq[i] / self.count - mean * mean).max(0.0);
                self.mean[i] = mean as f32;
                self.std[i] = (var.sqrt() as f32).max(self.min_std);
            }
        }
    }

    /// Normalise `rows` in place.
    pub fn normalize(&self, rows: &mut [f32]) {
        let d = self.dim();
        for row in rows.chunks_exact_mut(d) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = ((*x - m) / s).clamp(-self.clip, self.clip);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_to_zero_mean_unit_std_and_clips() {
        let mut n = Normalizer::new(2, 5.0);
        n.update(&[1.0, 10.0, 3.0, 10.0]);
        let mut x = vec![2.0, 10.0, 3.0, 1000.0];
        n.normalize(&mut x);
        // Dim 0: mean 2, std 1. Dim 1: constant, std floored at 0.01 and the outlier clipped.
        assert_eq!(x, vec![0.0, 0.0, 1.0, 5.0]);
    }

    #[test]
    fn starts_as_the_identity() {
        let n = Normalizer::new(3, 5.0);
        let mut x = vec![0.5, -1.0, 2.0];
        n.normalize(&mut x);
        assert_eq!(x, vec![0.5, -1.0, 2.0]);
    }
}
