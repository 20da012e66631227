//! The paper's recurrent network (`original-system.md` §4): a discrete-time,
//! synchronously updated sigmoid network, built once per state from its weights.
//!
//! Neurons are laid out `[inputs | outputs | hidden]`, N = I + O + H. Every
//! neuron feeds every non-input neuron (self-connections included). One
//! update with input u sets x_i = σ(u_i) for i < I, then for every i ≥ I
//! computes x'_i = σ(b_i + Σ_j W_ij x_j), j = 0..N−1 ascending, from the x
//! that already holds the new inputs and the old non-input values. The
//! summation order is fixed (no fused multiply-add) so a native baseline
//! written the same way is bit-identical, and σ uses the project's own
//! `exp` (`detmath`), so no result depends on the platform's libm.
//!
//! [`LaneSettle`] runs the settles of up to [`LANES`] networks of one shape
//! together (`sim::lockstep`): the same operations in the same order per
//! lane, so every lane gets the bits [`Ctrnn::settle`] gives; the lanes only
//! let the CPU overlap the otherwise serial chain of `exp`s and divisions.

use crate::rng::Rng;
use nalgebra::DMatrix;
use rand::Rng as _;

/// A network with its weights in units.
#[derive(Clone)]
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
    /// A number no other network built by this process has (a clone, with
    /// the same weights, keeps it): how `LaneSettle` knows a lane already
    /// holds these weights. Never part of a result, an equality or a print.
    id: u64,
}

/// The last `Ctrnn::id` given (0: none yet).
static LAST_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

impl PartialEq for Ctrnn {
    fn eq(&self, other: &Ctrnn) -> bool {
        (self.inputs, self.outputs, self.n) == (other.inputs, other.outputs, other.n)
            && self.w == other.w
            && self.bias == other.bias
    }
}

impl std::fmt::Debug for Ctrnn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ctrnn")
            .field("inputs", &self.inputs)
            .field("outputs", &self.outputs)
            .field("n", &self.n)
            .field("w", &self.w)
            .field("bias", &self.bias)
            .finish()
    }
}

/// Why `settle` refused its input.
#[derive(Clone, Debug, PartialEq)]
pub enum SettleError {
    /// Input `index` is not finite or outside [0, 1].
    InputOutOfRange { index: usize, value: f64 },
    /// The input vector does not have `inputs` values.
    WrongInputWidth { expected: usize, got: usize },
}

pub use crate::detmath::sigmoid;

impl Ctrnn {
    /// Number of genes for the given sizes: (N − I)·N weights + (O + H) biases.
    pub fn n_genes(inputs: usize, outputs: usize, hidden: usize) -> usize {
        let n = inputs + outputs + hidden;
        (n - inputs) * n + outputs + hidden
    }

    /// A network from its weights and biases in units, in the layout of
    /// §4: rows I..N−1 of W row-major, then the biases of neurons I..N−1
    /// (an evolved state holds them mapped from genes, w = lo + g·(hi − lo)).
    /// `None` when the count is wrong.
    pub fn from_weights(
        inputs: usize,
        outputs: usize,
        hidden: usize,
        values: &[f64],
    ) -> Option<Ctrnn> {
        let n = inputs + outputs + hidden;
        let rows = n - inputs;
        if values.len() != Ctrnn::n_genes(inputs, outputs, hidden) {
            return None;
        }
        // Row i of W (values[(i - I) * n ..]) becomes column i - I: exactly
        // nalgebra's column-major order.
        let w = DMatrix::from_column_slice(n, rows, &values[..rows * n]);
        let bias = values[rows * n..].to_vec();
        Some(Ctrnn {
            inputs,
            outputs,
            n,
            w,
            bias,
            id: LAST_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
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

    /// Whether `settle` takes `u`: its width, then each value in [0, 1], in order.
    pub fn check_input(&self, u: &[f64]) -> Result<(), SettleError> {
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
        Ok(())
    }

    /// Randomises the state (N draws `rng.random::<f64>()`, entries 0..N−1 in
    /// order), then applies `steps` updates with input `u`. On success
    /// [`Ctrnn::output`] gives x[I..I+O] (with `steps == 0`, the random
    /// state). The scratch is resized here and allocates nothing once warm.
    pub fn settle(
        &self,
        u: &[f64],
        steps: u32,
        rng: &mut Rng,
        s: &mut SettleScratch,
    ) -> Result<(), SettleError> {
        self.check_input(u)?;
        // The paper's shapes run on stack arrays with the sizes known at
        // compile time (fully unrolled, same operations in the same order).
        let fixed = match (self.n, self.inputs) {
            (6, 3) => self.settle_fixed::<6, 3>(u, steps, rng, &mut s.x),
            (13, 6) => self.settle_fixed::<13, 6>(u, steps, rng, &mut s.x),
            (9, 3) => self.settle_fixed::<9, 3>(u, steps, rng, &mut s.x),
            (11, 4) => self.settle_fixed::<11, 4>(u, steps, rng, &mut s.x),
            (2, 1) => self.settle_fixed::<2, 1>(u, steps, rng, &mut s.x),
            _ => false,
        };
        if fixed {
            return Ok(());
        }
        let (n, i0) = (self.n, self.inputs);
        let SettleScratch { x, next, pre } = s;
        x.resize(n, 0.0);
        for v in x.iter_mut() {
            *v = rng.random::<f64>();
        }
        next.resize(n, 0.0);
        let weights = self.w.as_slice();
        if weights.is_empty() || steps == 0 {
            // No update to run (and `chunks_exact(0)` would panic).
            return Ok(());
        }
        // The squashed inputs are the same every step, so they sit in both
        // buffers, and each step writes `next[i0..]` from `x`, then the
        // buffers swap. The sum b_i + W_i0·x_0 + ... runs over the inputs
        // first (j ascending), so that prefix is the same every step:
        // computing it once, in the same order, gives the same bits.
        for (i, &v) in u.iter().enumerate() {
            let sv = sigmoid(v);
            x[i] = sv;
            next[i] = sv;
        }
        pre.clear();
        for (c, col) in weights.chunks_exact(n).enumerate() {
            let mut acc = self.bias[c];
            for (w, xj) in col[..i0].iter().zip(&x[..i0]) {
                acc += w * xj;
            }
            pre.push(acc);
        }
        for _ in 0..steps {
            for ((col, &p), out) in weights
                .chunks_exact(n)
                .zip(pre.iter())
                .zip(next[i0..].iter_mut())
            {
                let mut acc = p;
                for (w, xj) in col[i0..].iter().zip(&x[i0..]) {
                    acc += w * xj;
                }
                *out = sigmoid(acc);
            }
            std::mem::swap(x, next);
        }
        Ok(())
    }

    /// [`Ctrnn::settle`] after its checks, for a network of `N` neurons of
    /// which `I` are inputs, on stack arrays; the state ends in `x`. The
    /// same draws and operations in the same order as the general path.
    /// `false` (nothing drawn) if the sizes do not match.
    fn settle_fixed<const N: usize, const I: usize>(
        &self,
        u: &[f64],
        steps: u32,
        rng: &mut Rng,
        x: &mut Vec<f64>,
    ) -> bool {
        let weights = self.w.as_slice();
        if self.n != N || weights.len() != N * (N - I) || self.bias.len() != N - I || u.len() != I {
            return false;
        }
        let mut s = [0.0f64; N];
        for v in s.iter_mut() {
            *v = rng.random::<f64>();
        }
        if steps > 0 {
            for (si, &v) in s.iter_mut().zip(u) {
                *si = sigmoid(v);
            }
            // The input part of each sum is the same every step.
            let mut pre = [0.0f64; N];
            for ((p, col), &b) in pre.iter_mut().zip(weights.chunks_exact(N)).zip(&self.bias) {
                let mut acc = b;
                for j in 0..I {
                    acc += col[j] * s[j];
                }
                *p = acc;
            }
            let mut next = s;
            for _ in 0..steps {
                for (r, col) in weights.chunks_exact(N).enumerate() {
                    let mut acc = pre[r];
                    for j in I..N {
                        acc += col[j] * s[j];
                    }
                    next[I + r] = sigmoid(acc);
                }
                s = next;
            }
        }
        x.clear();
        x.extend_from_slice(&s);
        true
    }

    /// The outputs x[I..I+O] after [`Ctrnn::settle`].
    pub fn output<'s>(&self, s: &'s SettleScratch) -> &'s [f64] {
        s.x.get(self.inputs..self.inputs + self.outputs)
            .unwrap_or(&[])
    }

    /// `settle` returning a fresh output vector (tests and tools; the
    /// interpreter keeps a scratch).
    pub fn settle_vec(
        &self,
        u: &[f64],
        steps: u32,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, SettleError> {
        let mut s = SettleScratch::default();
        self.settle(u, steps, rng, &mut s)?;
        Ok(self.output(&s).to_vec())
    }
}

/// Buffers for [`Ctrnn::settle`]: the state, the next state, and the
/// per-step constant part of each neuron's sum.
#[derive(Clone, Debug, Default)]
pub struct SettleScratch {
    x: Vec<f64>,
    next: Vec<f64>,
    pre: Vec<f64>,
}

impl SettleScratch {
    /// The whole state x after the last `settle`.
    pub fn state(&self) -> &[f64] {
        &self.x
    }
}

/// `LaneSettle::run` as a `pulp` operation: instantiated, and inlined, once
/// per instruction set, so the lane loops compile for each.
struct RunLanes<'a>(&'a mut LaneSettle, u32);

impl pulp::WithSimd for RunLanes<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.0.run_here(self.1)
    }
}

/// Networks settled together, at most this many at a time.
pub const LANES: usize = 16;

type Lanes = [f64; LANES];

/// The settles of up to [`LANES`] networks of one shape (neurons, inputs)
/// and one step count, run together: [`LaneSettle::load`] each lane (its
/// network, input and stream), [`LaneSettle::run`], then read each lane's
/// [`LaneSettle::output`]. Lane `l` ends with the bits `Ctrnn::settle` gives
/// for the same network, input and stream: the same draws (the lane's own
/// stream, in the same order), the same sums in the same order. Unloaded
/// lanes compute on zeros and are never read.
#[derive(Clone, Debug, Default)]
pub struct LaneSettle {
    n: usize,
    inputs: usize,
    outputs: usize,
    /// Column `c` (neuron `inputs + c`), row `j` at `c * n + j`.
    w: Vec<Lanes>,
    bias: Vec<Lanes>,
    /// The inputs u, squashed by `run` when it updates.
    u: Vec<Lanes>,
    x: Vec<Lanes>,
    next: Vec<Lanes>,
    pre: Vec<Lanes>,
    /// The `Ctrnn::id` whose weights and biases each lane holds (0: none).
    held: [u64; LANES],
}

impl LaneSettle {
    /// Makes the lanes ready for networks of this shape. The lanes keep the
    /// weights they hold when the shape is the one they have (a lane loaded
    /// again with the same network then copies only its input and state);
    /// lanes not loaded after this compute on whatever they hold, unread.
    pub fn begin(&mut self, n: usize, inputs: usize, outputs: usize) {
        let rows = n.saturating_sub(inputs);
        if (self.n, self.inputs, self.outputs) == (n, inputs, outputs)
            && self.w.len() == rows * n
            && self.x.len() == n
        {
            return;
        }
        self.held = [0; LANES];
        self.n = n;
        self.inputs = inputs;
        self.outputs = outputs;
        for (v, len) in [
            (&mut self.w, rows * n),
            (&mut self.bias, rows),
            (&mut self.u, inputs),
            (&mut self.x, n),
            (&mut self.next, n),
            (&mut self.pre, rows),
        ] {
            v.clear();
            v.resize(len, [0.0; LANES]);
        }
    }

    /// Loads lane `l` with a network of the shape given to `begin` and an
    /// input it accepts (`Ctrnn::check_input`), and draws its random state
    /// from `rng` as `settle` does. `false`, drawing nothing, if the shape
    /// or the input width does not match or `l` is out of range.
    pub fn load(&mut self, l: usize, net: &Ctrnn, u: &[f64], rng: &mut Rng) -> bool {
        let weights = net.w.as_slice();
        if l >= LANES
            || net.n != self.n
            || net.inputs != self.inputs
            || net.outputs != self.outputs
            || u.len() != self.inputs
            || weights.len() != self.w.len()
            || net.bias.len() != self.bias.len()
        {
            return false;
        }
        if self.held[l] != net.id {
            for (dst, &v) in self.w.iter_mut().zip(weights) {
                dst[l] = v;
            }
            for (dst, &v) in self.bias.iter_mut().zip(&net.bias) {
                dst[l] = v;
            }
            self.held[l] = net.id;
        }
        for (dst, &v) in self.u.iter_mut().zip(u) {
            dst[l] = v;
        }
        for dst in self.x.iter_mut() {
            dst[l] = rng.random::<f64>();
        }
        true
    }

    /// Applies `steps` updates to every lane, compiled for the widest
    /// vectors the CPU has (`pulp` picks them at run time, safely): the same
    /// IEEE operations in the same order at every width (Rust never fuses a
    /// multiply and an add), so the same bits.
    pub fn run(&mut self, steps: u32) {
        pulp::Arch::new().dispatch(RunLanes(self, steps));
    }

    #[inline(always)]
    fn run_here(&mut self, steps: u32) {
        // The paper's shapes run on stack arrays with the sizes known at
        // compile time, as `Ctrnn::settle`'s do (the same operations in the
        // same order): `cargo bench --bench kernel`.
        let fixed = match (self.n, self.inputs) {
            (6, 3) => self.run_fixed::<6, 3, 3>(steps),
            (13, 6) => self.run_fixed::<13, 6, 7>(steps),
            _ => false,
        };
        if fixed {
            return;
        }
        let (n, i0) = (self.n, self.inputs);
        if steps == 0 || self.w.is_empty() {
            return;
        }
        for (x, u) in self.x.iter_mut().zip(&self.u) {
            for l in 0..LANES {
                x[l] = sigmoid(u[l]);
            }
        }
        // As in `settle`: the input part of each sum, once, in order.
        for ((p, col), b) in self
            .pre
            .iter_mut()
            .zip(self.w.chunks_exact(n))
            .zip(&self.bias)
        {
            let mut acc = *b;
            for (w, xj) in col[..i0].iter().zip(&self.x[..i0]) {
                for l in 0..LANES {
                    acc[l] += w[l] * xj[l];
                }
            }
            *p = acc;
        }
        self.next.copy_from_slice(&self.x);
        for _ in 0..steps {
            for ((col, p), out) in self
                .w
                .chunks_exact(n)
                .zip(&self.pre)
                .zip(self.next[i0..].iter_mut())
            {
                let mut acc = *p;
                for (w, xj) in col[i0..].iter().zip(&self.x[i0..]) {
                    for l in 0..LANES {
                        acc[l] += w[l] * xj[l];
                    }
                }
                *out = acc;
            }
            squash_rows(&mut self.next[i0..]);
            std::mem::swap(&mut self.x, &mut self.next);
        }
    }

    /// `run_here` for `N` neurons of which `I` are inputs (`R` = N − I
    /// rows); `false`, touching nothing, for another shape.
    #[inline(always)]
    fn run_fixed<const N: usize, const I: usize, const R: usize>(&mut self, steps: u32) -> bool {
        if N != I + R
            || self.n != N
            || self.w.len() != R * N
            || self.bias.len() != R
            || self.u.len() != I
            || self.x.len() != N
        {
            return false;
        }
        if steps == 0 {
            return true;
        }
        let mut x = [[0.0; LANES]; N];
        x.copy_from_slice(&self.x);
        for (x, u) in x.iter_mut().zip(&self.u) {
            for l in 0..LANES {
                x[l] = sigmoid(u[l]);
            }
        }
        let mut w = [[[0.0; LANES]; N]; R];
        for (row, col) in w.iter_mut().zip(self.w.chunks_exact(N)) {
            row.copy_from_slice(col);
        }
        let mut pre = [[0.0; LANES]; R];
        for ((p, row), b) in pre.iter_mut().zip(&w).zip(&self.bias) {
            let mut acc = *b;
            for (w, xj) in row[..I].iter().zip(&x[..I]) {
                for l in 0..LANES {
                    acc[l] += w[l] * xj[l];
                }
            }
            *p = acc;
        }
        for _ in 0..steps {
            let mut next = pre;
            for (acc, row) in next.iter_mut().zip(&w) {
                for (w, xj) in row[I..].iter().zip(&x[I..]) {
                    for l in 0..LANES {
                        acc[l] += w[l] * xj[l];
                    }
                }
            }
            squash_rows(&mut next);
            x[I..].copy_from_slice(&next);
        }
        self.x.copy_from_slice(&x);
        true
    }

    /// Lane `l`'s outputs x[I..I+O] after `run`, in order.
    pub fn output(&self, l: usize) -> impl Iterator<Item = f64> + '_ {
        let l = l.min(LANES - 1);
        let end = (self.inputs + self.outputs).min(self.x.len());
        self.x[self.inputs.min(end)..end].iter().map(move |v| v[l])
    }
}

/// σ of every lane of every row, in place: two rows at a time, so that
/// [`crate::detmath::sigmoid_array`] interleaves 32 lanes' operations (one
/// row at a time leaves the divisions' latency exposed; three rows spill
/// registers: `cargo bench --bench kernel`, 241, 191 and 200 ns per
/// explorer settle).
#[inline(always)]
fn squash_rows(mut rows: &mut [Lanes]) {
    while rows.len() >= 2 {
        let (head, tail) = rows.split_at_mut(2);
        squash_group::<2, { 2 * LANES }>(head);
        rows = tail;
    }
    if rows.len() == 1 {
        squash_group::<1, LANES>(rows);
    }
}

/// σ of the `R` rows of `rows` (`K` = `R` · LANES numbers) as one array.
#[inline(always)]
fn squash_group<const R: usize, const K: usize>(rows: &mut [Lanes]) {
    let mut z = [0.0f64; K];
    for (chunk, row) in z.chunks_exact_mut(LANES).zip(rows.iter()) {
        chunk.copy_from_slice(row);
    }
    crate::detmath::sigmoid_array(&mut z);
    for (chunk, row) in z.chunks_exact(LANES).zip(rows.iter_mut()) {
        row.copy_from_slice(chunk);
    }
}
