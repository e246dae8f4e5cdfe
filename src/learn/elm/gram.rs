//! The Gram matrix `[H | Y]'[H | Y]` of a wide design (a thousand neurons
//! and more) as a symmetric rank-k update on faer's matrix products.
//!
//! The register-tiled pass of `stream.rs` adds each sub-block's product
//! into a per-block Gram matrix: at `L = 1600` that matrix is 20 MB, far out
//! of cache, and it is read and written once per few dozen rows, so the
//! pass runs at memory speed. Here H is computed a few hundred rows at a
//! time into one buffer, and the lower triangle of the Gram matrix is
//! updated by faer's blocked products (packed panels, register kernels),
//! which keep the operands in cache and touch only half the matrix.
//!
//! Work is split over the Gram matrix's column panels, each updated by one
//! thread from every row in row order, so no partial sums are added and
//! every entry's bits depend on the shapes alone, not on the thread count.

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

use super::packed::{BLOCK, Chunk};
use super::stream::{Augmented, SUB_ROWS, augmented_block};
use crate::simd::clear_upper_vector_state;

/// Columns of `[H | Y]` (padded to whole chunks) from which the Gram
/// matrix is built here rather than by the register-tiled pass: below,
/// the whole matrix stays in cache and that pass's fixed tiles win.
pub(super) const WIDE_COLUMNS: usize = 256;

/// Rows of `[H | Y]` per product: enough for the products to run at their
/// kernels' speed (their inner blocking is about this deep), few enough
/// that the buffer (3 MB at `L = 1600`) stays in the last-level cache
/// (1024 and 2048 rows were slower, 128 too; see the commit message).
const PRODUCT_ROWS: usize = 256;

/// Columns of the Gram matrix per parallel task: narrow enough that the
/// triangle's uneven panels balance over the threads, wide enough that
/// each product amortises the packing of its left-hand side.
const PANEL: usize = 128;

/// `[H | Y]'[H | Y]` for the training rows of `aug`, as the register-tiled
/// pass returns it: `cols x cols` values (`cols = 8 width`) with entry
/// `(i, j)`, `i <= j`, at `i * cols + j` (the rest 0).
pub(super) fn gram_wide(aug: &Augmented) -> Vec<f64> {
    let (w, n) = (aug.width, aug.inputs.n_rows());
    let cols = w * BLOCK;
    // Column-major, the lower triangle: entry (j, i), j >= i, sits at
    // i * cols + j, the upper triangle's place in the row-major layout.
    let mut g = vec![0.0; cols * cols];
    let mut a: Vec<Chunk> = vec![[0.0; BLOCK]; PRODUCT_ROWS.min(n) * w];
    for start in (0..n).step_by(PRODUCT_ROWS) {
        let rows = PRODUCT_ROWS.min(n - start);
        let a = &mut a[..rows * w];
        a.par_chunks_mut(SUB_ROWS * w)
            .enumerate()
            .for_each(|(i, part)| {
                let job = aug.rows_job(start + i * SUB_ROWS, part.len() / w);
                augmented_block(&job, part);
            });
        // In place, row-major: A' is then column-major, so the products
        // pack their left-hand side (rows of A') with vector loads; a
        // column-major copy of A made them gather it one value at a time
        // and cost a transpose besides.
        let a = MatRef::from_row_major_slice(a.as_flattened(), rows, cols);
        g.par_chunks_mut(PANEL * cols)
            .enumerate()
            .for_each(|(p, panel)| {
                let width = panel.len() / cols;
                let dst = MatMut::from_column_major_slice_mut(panel, cols, width);
                update_panel(dst, a, p * PANEL);
                clear_upper_vector_state();
            });
    }
    g
}

/// Rows `c0..` of columns `c0..c0 + width` of the lower triangle of `A'A`
/// (`dst` is those columns, all rows): the diagonal
/// block's lower triangle and the rectangle below it.
fn update_panel(dst: MatMut<'_, f64>, a: MatRef<'_, f64>, c0: usize) {
    let width = dst.ncols();
    let cols = dst.nrows();
    let lhs = a.transpose().subrows(c0, cols - c0);
    let rhs = a.subcols(c0, width);
    let (diagonal, below) = dst.subrows_mut(c0, cols - c0).split_at_row_mut(width);
    let (lhs_diagonal, lhs_below) = lhs.split_at_row(width);
    triangular::matmul(
        diagonal,
        BlockStructure::TriangularLower,
        Accum::Add,
        lhs_diagonal,
        BlockStructure::Rectangular,
        rhs,
        BlockStructure::Rectangular,
        1.0,
        Par::Seq,
    );
    if below.nrows() > 0 {
        matmul(below, Accum::Add, lhs_below, rhs, 1.0, Par::Seq);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::elm::Activation;
    use crate::learn::elm::layers::Layers;
    use crate::learn::elm::stream::gram_block;
    use crate::learn::elm::testing::*;
    use crate::matrix::RowMatrix;

    /// A layer of `l` sigmoids of 3 inputs with seeded weights.
    fn wide_layers(l: usize) -> Layers {
        let w = RowMatrix::from_vec(
            l,
            3,
            (0..3 * l)
                .map(|i| ((i * 37 % 101) as f64 - 50.0) / 50.0)
                .collect(),
        )
        .unwrap();
        let b = (0..l)
            .map(|i| ((i * 53 % 97) as f64 - 48.0) / 48.0)
            .collect();
        Layers::new(Activation::Sigmoid, w, b, RowMatrix::zeros(l, 0))
    }

    /// The products' Gram matrix equals the register-tiled pass's on and
    /// above the diagonal (to rounding: the sums run in another order),
    /// is 0 below it, and has the same bits from run to run, on shapes
    /// whose panels and row batches end short.
    #[test]
    fn wide_gram_equals_the_tiled_pass_and_repeats_its_bits() {
        // 300 neurons + 2 outputs: 38 chunks, 304 columns, 3 panels (the
        // last 48 wide); 700 rows: 2 whole batches of products and a short one.
        let x = queries(700);
        let y = targets(&x);
        let layers = wide_layers(300);
        let aug = Augmented::new(&layers, &x, &y, 1024);
        let cols = aug.width * BLOCK;
        assert!(cols >= WIDE_COLUMNS && !cols.is_multiple_of(PANEL));
        let wide = gram_wide(&aug);
        let tiled = aug.sum_blocks(BLOCK * aug.width * aug.width, gram_block);
        let scale = tiled.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..cols {
            for j in 0..cols {
                let (ours, theirs) = (wide[i * cols + j], tiled[i * cols + j]);
                if i <= j {
                    assert!(
                        (ours - theirs).abs() <= 1e-13 * scale,
                        "({i}, {j}): {ours} vs {theirs}"
                    );
                } else {
                    assert_eq!(ours, 0.0, "below the diagonal: ({i}, {j})");
                }
            }
        }
        let bits = |g: &[f64]| g.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&gram_wide(&aug)), bits(&wide));
        let one_thread = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| gram_wide(&aug));
        assert_eq!(bits(&one_thread), bits(&wide), "bits depend on the threads");
    }
}
