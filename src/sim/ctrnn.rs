//! The paper's recurrent network (`original-system.md` §4): a discrete-time,
//! synchronously updated sigmoid network, built once per state from its genes.
//!
//! Neurons are laid out `[inputs | outputs | hidden]`, N = I + O + H. Every
//! neuron feeds every non-input neuron (self-connections included). One
//! update with input u sets x_i = σ(u_i) for i < I, then for every i ≥ I
//! computes x'_i = σ(b_i + Σ_j W_ij x_j), j = 0..N−1 ascending, from the x
//! that already holds the new inputs and the old non-input values. The
//! summation order is fixed (no fused multiply-add) so a native baseline
//! written the same way is bit-identical.

use super::rng::Rng;
use nalgebra::DMatrix;
use rand::Rng as _;

/// A network with its weights mapped from genes.
#[derive(Clone, Debug, PartialEq)]
pub struct Ctrnn {
    inputs: usize,
    outputs: usize,
    n: usize,
    /// W transposed and without the (unused) input rows: column `c` holds the
    /// weights into neuron `inputs + c` from neurons 0..n, so the inner sum
    /// reads one contiguous column.
    w: DMatrix<f64>,
    /// Biases of neurons `inputs..n`.
    bias: Vec<f64>,
}

/// Why `settle` refused its input.
#[derive(Clone, Debug, PartialEq)]
pub enum SettleError {
    /// Input `index` is not finite or outside [0, 1].
    InputOutOfRange { index: usize, value: f64 },
    /// The input vector does not have `inputs` values.
    WrongInputWidth { expected: usize, got: usize },
}

/// σ(z) = 1 / (1 + e^(−z)).
#[inline]
pub fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

impl Ctrnn {
    /// Number of genes for the given sizes: (N − I)·N weights + (O + H) biases.
    pub fn n_genes(inputs: usize, outputs: usize, hidden: usize) -> usize {
        let n = inputs + outputs + hidden;
        (n - inputs) * n + outputs + hidden
    }

    /// Maps genes to weights, w = lo + g·(hi − lo), in the layout of §4: rows
    /// I..N−1 of W row-major, then the biases of neurons I..N−1. `None` when
    /// the gene count is wrong.
    pub fn from_genes(
        inputs: usize,
        outputs: usize,
        hidden: usize,
        lo: f64,
        hi: f64,
        genes: &[f64],
    ) -> Option<Ctrnn> {
        let n = inputs + outputs + hidden;
        let rows = n - inputs;
        if genes.len() != Ctrnn::n_genes(inputs, outputs, hidden) {
            return None;
        }
        let map = |g: &f64| lo + g * (hi - lo);
        // Row i of W (genes[(i - I) * n ..]) becomes column i - I: exactly
        // nalgebra's column-major order.
        let weights: Vec<f64> = genes[..rows * n].iter().map(map).collect();
        let w = DMatrix::from_vec(n, rows, weights);
        let bias = genes[rows * n..].iter().map(map).collect();
        Some(Ctrnn {
            inputs,
            outputs,
            n,
            w,
            bias,
        })
    }

    pub fn inputs(&self) -> usize {
        self.inputs
    }

    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Total neurons N.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// W_ij for a non-input neuron i (≥ I); 0 for input rows, which are unused.
    pub fn weight(&self, i: usize, j: usize) -> f64 {
        if i < self.inputs || i >= self.n || j >= self.n {
            return 0.0;
        }
        self.w[(j, i - self.inputs)]
    }

    /// b_i for a non-input neuron i; 0 for inputs.
    pub fn bias(&self, i: usize) -> f64 {
        if i < self.inputs {
            return 0.0;
        }
        self.bias.get(i - self.inputs).copied().unwrap_or(0.0)
    }

    /// Randomises the state (N draws `rng.random::<f64>()`, entries 0..N−1 in
    /// order), then applies `steps` updates with input `u`. On success the
    /// outputs are `x[inputs..inputs + outputs]`. `x` and `next` are caller
    /// scratch (resized here, no allocation once warm).
    pub fn settle(
        &self,
        u: &[f64],
        steps: u32,
        rng: &mut Rng,
        x: &mut Vec<f64>,
        next: &mut Vec<f64>,
    ) -> Result<(), SettleError> {
        if u.len() != self.inputs {
            return Err(SettleError::WrongInputWidth {
                expected: self.inputs,
                got: u.len(),
            });
        }
        for (index, &value) in u.iter().enumerate() {
            if !(0.0..=1.0).contains(&value) {
                return Err(SettleError::InputOutOfRange { index, value });
            }
        }
        let n = self.n;
        let i0 = self.inputs;
        x.clear();
        for _ in 0..n {
            x.push(rng.random::<f64>());
        }
        // The squashed inputs are the same every step: compute them once.
        next.clear();
        next.extend(u.iter().map(|&v| sigmoid(v)));
        next.resize(n, 0.0);
        let weights = self.w.as_slice();
        if weights.is_empty() {
            // No non-input neurons (and `chunks_exact(0)` would panic).
            return Ok(());
        }
        for _ in 0..steps {
            x[..i0].copy_from_slice(&next[..i0]);
            for (c, col) in weights.chunks_exact(n).enumerate() {
                let mut acc = self.bias[c];
                for (w, xj) in col.iter().zip(x.iter()) {
                    acc += w * xj;
                }
                next[i0 + c] = sigmoid(acc);
            }
            x[i0..].copy_from_slice(&next[i0..]);
        }
        Ok(())
    }

    /// `settle` returning a fresh output vector (tests and tools; the
    /// interpreter uses the scratch form).
    pub fn settle_vec(
        &self,
        u: &[f64],
        steps: u32,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, SettleError> {
        let (mut x, mut next) = (Vec::new(), Vec::new());
        self.settle(u, steps, rng, &mut x, &mut next)?;
        Ok(x[self.inputs..self.inputs + self.outputs].to_vec())
    }
}
