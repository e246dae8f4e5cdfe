//! The hidden layer neuron-major in lane blocks of 8, and the kernels that
//! run one input row across the neurons of a block in vector registers:
//! the three activations, the prediction and the rows of H.

use super::hyperparams::Activation;
use crate::matrix::RowMatrix;
use crate::simd::{Lanes, UNCLAMPED_LIMIT, exp_many, reduce_sum, sigmoid_many, tanh_many};

/// Neurons per lane block: the 8 lanes of [`Lanes`].
pub(super) const BLOCK: usize = 8;

/// Lane blocks whose activations are computed side by side (see
/// [`crate::simd::exp_many`]): independent chains hide each other's
/// latency. Three beat two (which share one division), four was slower
/// and six no faster; commit 723532d holds the figures.
const GROUP: usize = 3;

// `for_hidden_groups` finishes with at most one group of 2 and one of 1.
const _: () = assert!(GROUP <= 3);

/// Outputs accumulated per pass over the neurons in a prediction (more
/// outputs recompute the hidden layer once per group of this many): the
/// paper's two servo commands, each in one register.
pub(super) const OUTPUT_GROUP: usize = 2;

/// One lane block: 8 values, 8-aligned in their parent layout.
pub(super) type Chunk = [f64; BLOCK];

/// The layers neuron-major in lane blocks of 8 neurons, so that one query
/// runs across neurons in vector registers; `L` is padded to `8 * n_chunks`.
/// Block `c` has `d_in` weight chunks at `weights[c * d_in..]` (input `k`'s
/// weights for its 8 neurons), a bias chunk, a mask chunk (all-ones bits
/// for real neurons, 0 for padding ones, whose outputs are zeroed: an RBF's
/// `inf * 0` would be NaN) and `out_slots` output-weight chunks at
/// `beta[c * out_slots..]` (`d_out` rounded up to [`OUTPUT_GROUP`]). Padding
/// neurons and outputs have zero weights, bias and beta.
///
/// `unclamped_input` is the largest `max_k |x_k|` of an input row for which
/// every neuron's pre-activation is provably within
/// [`UNCLAMPED_LIMIT`], so the sigmoid and tanh kernels skip their clamps
/// for that row (two of the two dozen operations per lane block) and give
/// the same bits; negative when no row qualifies.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Packed {
    pub(super) n_inputs: usize,
    pub(super) n_outputs: usize,
    pub(super) n_hidden: usize,
    pub(super) n_chunks: usize,
    pub(super) out_slots: usize,
    pub(super) weights: Vec<Chunk>,
    pub(super) biases: Vec<Chunk>,
    pub(super) mask: Vec<Chunk>,
    pub(super) beta: Vec<Chunk>,
    pub(super) unclamped_input: f64,
}

impl Packed {
    pub(super) fn new(
        input_weights: &RowMatrix,
        biases: &[f64],
        output_weights: &RowMatrix,
    ) -> Packed {
        let l = biases.len();
        let n_chunks = l.div_ceil(BLOCK);
        // Per lane block, `slots` chunks: the columns of `m` for its 8 rows.
        let chunked = |m: &RowMatrix, slots: usize| {
            let mut t = vec![[0.0; BLOCK]; n_chunks * slots];
            for (i, row) in m.rows().enumerate() {
                for (k, v) in row.iter().enumerate() {
                    t[(i / BLOCK) * slots + k][i % BLOCK] = *v;
                }
            }
            t
        };
        let mut b = vec![[0.0; BLOCK]; n_chunks];
        let mut mask = vec![[0.0; BLOCK]; n_chunks];
        for (i, v) in biases.iter().enumerate() {
            b[i / BLOCK][i % BLOCK] = *v;
            mask[i / BLOCK][i % BLOCK] = f64::from_bits(u64::MAX);
        }
        let out_slots = output_weights.n_cols().div_ceil(OUTPUT_GROUP) * OUTPUT_GROUP;
        Packed {
            unclamped_input: unclamped_input(input_weights, biases),
            n_inputs: input_weights.n_cols(),
            n_outputs: output_weights.n_cols(),
            n_hidden: l,
            n_chunks,
            out_slots,
            weights: chunked(input_weights, input_weights.n_cols()),
            biases: b,
            mask,
            beta: chunked(output_weights, out_slots),
        }
    }

    /// The outputs of lane blocks `c0..c0 + K` for input `x` (padding lanes 0).
    /// Only the last block can hold padding neurons, so only it is masked.
    #[inline(always)]
    fn hidden_group<S: Lanes, A: Neuron, const K: usize, const CLAMP: bool>(
        &self,
        s: S,
        c0: usize,
        x: &[f64],
    ) -> [S::V; K] {
        let mut h = A::blocks::<S, K, CLAMP>(s, self, c0, x);
        let padded = !self.n_hidden.is_multiple_of(BLOCK);
        for (j, h) in h.iter_mut().enumerate() {
            if padded && c0 + j + 1 == self.n_chunks {
                *h = s.and(*h, s.load(&self.mask[c0 + j]));
            }
        }
        h
    }

    /// Whether input `x` is within `unclamped_input` (NaN is not), so its
    /// activations may skip their clamps, which leaves the bits as they are.
    #[inline(always)]
    fn unclamped(&self, x: &[f64]) -> bool {
        let limit = self.unclamped_input;
        limit >= 0.0 && x.iter().all(|v| v.abs() <= limit)
    }

    /// Calls `f(c0, h)` for the lane blocks of input `x` in order, in groups
    /// of [`GROUP`] computed side by side, then what is left in a group of 2
    /// and one of 1, `f` a [`HiddenSink`].
    #[inline(always)]
    fn for_hidden_groups<S: Lanes, A: Neuron, const CLAMP: bool>(
        &self,
        s: S,
        x: &[f64],
        f: &mut impl HiddenSink<S>,
    ) {
        let nc = self.n_chunks;
        let mut c = 0;
        while c + GROUP <= nc {
            f.take(s, c, &self.hidden_group::<S, A, GROUP, CLAMP>(s, c, x));
            c += GROUP;
        }
        if c + 2 <= nc {
            f.take(s, c, &self.hidden_group::<S, A, 2, CLAMP>(s, c, x));
            c += 2;
        }
        if c < nc {
            f.take(s, c, &self.hidden_group::<S, A, 1, CLAMP>(s, c, x));
        }
    }

    /// Adds `h` times lane block `c`'s output weights for outputs
    /// `g..g + OUTPUT_GROUP` to `acc`.
    #[inline(always)]
    fn accumulate<S: Lanes>(
        &self,
        s: S,
        acc: &mut [S::V; OUTPUT_GROUP],
        h: S::V,
        c: usize,
        g: usize,
    ) {
        let at = c * self.out_slots + g;
        let beta: &[Chunk; OUTPUT_GROUP] = self.beta[at..at + OUTPUT_GROUP]
            .try_into()
            .expect("OUTPUT_GROUP chunks");
        for (acc, beta) in acc.iter_mut().zip(beta) {
            *acc = s.mul_add(h, s.load(beta), *acc);
        }
    }

    /// `out = sum_i h_i(x) beta_i` for the first `d_out` entries of `out`.
    /// Each output sums its neurons in 8 partial sums (lane `i % 8`, in
    /// neuron order), then adds the lanes in one fixed tree, so the bits do
    /// not depend on the backend.
    #[inline(always)]
    fn predict_one<S: Lanes, A: Neuron>(&self, s: S, x: &[f64], out: &mut [f64]) {
        if self.unclamped(x) {
            self.predict_one_as::<S, A, false>(s, x, out);
        } else {
            self.predict_one_as::<S, A, true>(s, x, out);
        }
    }

    #[inline(always)]
    fn predict_one_as<S: Lanes, A: Neuron, const CLAMP: bool>(
        &self,
        s: S,
        x: &[f64],
        out: &mut [f64],
    ) {
        let m = out.len().min(self.n_outputs);
        for g in (0..m).step_by(OUTPUT_GROUP) {
            let mut sink = Accumulate {
                packed: self,
                acc: [s.splat(0.0); OUTPUT_GROUP],
                g,
            };
            self.for_hidden_groups::<S, A, CLAMP>(s, x, &mut sink);
            let gm = (m - g).min(OUTPUT_GROUP);
            for (o, a) in out[g..g + gm].iter_mut().zip(sink.acc) {
                *o = reduce_sum(s, a);
            }
        }
    }

    /// H for the rows of `inputs` (rows of `d_in` values back to back) into
    /// `out`, rows of `width >= n_chunks` chunks; the first `n_chunks` of
    /// each row are written.
    #[inline(always)]
    pub(super) fn hidden_rows<S: Lanes, A: Neuron>(
        &self,
        s: S,
        inputs: &[f64],
        width: usize,
        out: &mut [Chunk],
    ) {
        let rows = inputs.chunks_exact(self.n_inputs.max(1));
        for (x, o) in rows.zip(out.chunks_exact_mut(width.max(1))) {
            if self.unclamped(x) {
                self.hidden_row::<S, A, false>(s, x, o);
            } else {
                self.hidden_row::<S, A, true>(s, x, o);
            }
        }
    }

    #[inline(always)]
    fn hidden_row<S: Lanes, A: Neuron, const CLAMP: bool>(&self, s: S, x: &[f64], o: &mut [Chunk]) {
        self.for_hidden_groups::<S, A, CLAMP>(s, x, &mut Store(o));
    }
}

/// What a kernel does with each group of hidden outputs from
/// [`Packed::for_hidden_groups`]: a trait whose method is `inline(always)`
/// rather than a closure, which the compiler may leave out of line once
/// a kernel holds several copies of it (one per activation and clamp), and
/// outside the kernel's target features every vector operation in it is
/// then a call (single queries ran 2.5x slower so).
trait HiddenSink<S: Lanes> {
    /// Lane blocks `c0..c0 + h.len()` of the hidden layer are `h`.
    fn take(&mut self, s: S, c0: usize, h: &[S::V]);
}

/// `acc += h_c beta_c` for outputs `g..g + OUTPUT_GROUP`.
struct Accumulate<'a, S: Lanes> {
    packed: &'a Packed,
    acc: [S::V; OUTPUT_GROUP],
    g: usize,
}

impl<S: Lanes> HiddenSink<S> for Accumulate<'_, S> {
    #[inline(always)]
    fn take(&mut self, s: S, c0: usize, h: &[S::V]) {
        for (j, h) in h.iter().enumerate() {
            self.packed.accumulate(s, &mut self.acc, *h, c0 + j, self.g);
        }
    }
}

/// The hidden outputs into a row of chunks.
struct Store<'a>(&'a mut [Chunk]);

impl<S: Lanes> HiddenSink<S> for Store<'_> {
    #[inline(always)]
    fn take(&mut self, s: S, c0: usize, h: &[S::V]) {
        for (j, h) in h.iter().enumerate() {
            s.store(*h, &mut self.0[c0 + j]);
        }
    }
}

/// One activation on `K` lane blocks at once, so each kernel is compiled for
/// one activation with no branch inside its loops.
pub(super) trait Neuron {
    /// The outputs of lane blocks `c0..c0 + K` of `p` for input `x`, padding
    /// lanes included (masked by the caller); `CLAMP` false only for inputs
    /// within `p.unclamped_input`.
    fn blocks<S: Lanes, const K: usize, const CLAMP: bool>(
        s: S,
        p: &Packed,
        c0: usize,
        x: &[f64],
    ) -> [S::V; K];
}

/// The largest `X` such that `|b_i| + X sum_k |w_ik| <= UNCLAMPED_LIMIT / 2`
/// for every neuron `i`: a bound on `|b_i + sum_k w_ik x_k|` for
/// `max_k |x_k| <= X` with a factor of 2 to spare for its rounding (-1
/// when no `X` qualifies, so no row skips the clamps).
fn unclamped_input(input_weights: &RowMatrix, biases: &[f64]) -> f64 {
    let half = UNCLAMPED_LIMIT / 2.0;
    let mut limit = f64::INFINITY;
    for (w, b) in input_weights.rows().zip(biases) {
        let sum: f64 = w.iter().map(|w| w.abs()).sum();
        let room = half - b.abs();
        if room.is_nan() || room < 0.0 || sum.is_nan() {
            return -1.0;
        }
        if sum > 0.0 {
            limit = limit.min(room / sum);
        }
    }
    limit
}

pub(super) struct SigmoidNeuron;
pub(super) struct TanhNeuron;
pub(super) struct RbfNeuron;

/// `b_i + sum_k w_ik x_k` for lane blocks `c0..c0 + K`, in fused steps in
/// input order.
#[inline(always)]
fn pre_activation<S: Lanes, const K: usize>(s: S, p: &Packed, c0: usize, x: &[f64]) -> [S::V; K] {
    let d = p.n_inputs;
    let mut a = [s.splat(0.0); K];
    for (j, a) in a.iter_mut().enumerate() {
        *a = s.load(&p.biases[c0 + j]);
    }
    for (k, &xk) in x.iter().enumerate().take(d) {
        let xk = s.splat(xk);
        for (j, a) in a.iter_mut().enumerate() {
            *a = s.mul_add(s.load(&p.weights[(c0 + j) * d + k]), xk, *a);
        }
    }
    a
}

impl Neuron for SigmoidNeuron {
    #[inline(always)]
    fn blocks<S: Lanes, const K: usize, const CLAMP: bool>(
        s: S,
        p: &Packed,
        c0: usize,
        x: &[f64],
    ) -> [S::V; K] {
        sigmoid_many::<S, K, CLAMP>(s, pre_activation(s, p, c0, x))
    }
}

impl Neuron for TanhNeuron {
    #[inline(always)]
    fn blocks<S: Lanes, const K: usize, const CLAMP: bool>(
        s: S,
        p: &Packed,
        c0: usize,
        x: &[f64],
    ) -> [S::V; K] {
        tanh_many::<S, K, CLAMP>(s, pre_activation(s, p, c0, x))
    }
}

impl Neuron for RbfNeuron {
    /// `exp(-gamma_i |x - c_i|^2)`, always clamped: `exp_many`'s clamp
    /// bounds the squared distance, which the inputs' size does not.
    #[inline(always)]
    fn blocks<S: Lanes, const K: usize, const CLAMP: bool>(
        s: S,
        p: &Packed,
        c0: usize,
        x: &[f64],
    ) -> [S::V; K] {
        let d = p.n_inputs;
        let mut q = [s.splat(0.0); K];
        for (k, &xk) in x.iter().enumerate().take(d) {
            let xk = s.splat(xk);
            for (j, q) in q.iter_mut().enumerate() {
                let diff = s.sub(xk, s.load(&p.weights[(c0 + j) * d + k]));
                *q = s.mul_add(diff, diff, *q);
            }
        }
        let mut z = q;
        for (j, z) in z.iter_mut().enumerate() {
            *z = s.sub(s.splat(0.0), s.mul(*z, s.load(&p.biases[c0 + j])));
        }
        exp_many(s, z)
    }
}

/// Calls `$f::<$s, A>(args)` with `A` the neuron type of `$activation`.
macro_rules! with_neuron {
    ($activation:expr, $f:ident :: <$s:ty>($($arg:expr),*)) => {
        match $activation {
            $crate::learn::elm::hyperparams::Activation::Sigmoid => {
                $f::<$s, $crate::learn::elm::packed::SigmoidNeuron>($($arg),*)
            }
            $crate::learn::elm::hyperparams::Activation::Tanh => {
                $f::<$s, $crate::learn::elm::packed::TanhNeuron>($($arg),*)
            }
            $crate::learn::elm::hyperparams::Activation::Rbf => {
                $f::<$s, $crate::learn::elm::packed::RbfNeuron>($($arg),*)
            }
        }
    };
}

pub(super) use with_neuron;

#[inline(always)]
pub(super) fn predict_kernel<S: Lanes>(
    s: S,
    p: &Packed,
    a: Activation,
    x: &[f64],
    out: &mut [f64],
) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, p: &Packed, x: &[f64], out: &mut [f64]) {
        p.predict_one::<S, A>(s, x, out);
    }
    with_neuron!(a, run::<S>(s, p, x, out))
}

/// [`Packed::predict_one`] for every row of `inputs` (rows of `d_in` values
/// back to back) into `out` (rows of `d_out`).
#[inline(always)]
pub(super) fn predict_rows_kernel<S: Lanes>(
    s: S,
    p: &Packed,
    a: Activation,
    inputs: &[f64],
    out: &mut [f64],
) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, p: &Packed, inputs: &[f64], out: &mut [f64]) {
        let rows = inputs.chunks_exact(p.n_inputs);
        for (x, o) in rows.zip(out.chunks_exact_mut(p.n_outputs)) {
            p.predict_one::<S, A>(s, x, o);
        }
    }
    with_neuron!(a, run::<S>(s, p, inputs, out))
}

#[inline(always)]
pub(super) fn hidden_rows_kernel<S: Lanes>(
    s: S,
    p: &Packed,
    a: Activation,
    inputs: &[f64],
    width: usize,
    out: &mut [Chunk],
) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, p: &Packed, inputs: &[f64], width: usize, out: &mut [Chunk]) {
        p.hidden_rows::<S, A>(s, inputs, width, out);
    }
    with_neuron!(a, run::<S>(s, p, inputs, width, out))
}
