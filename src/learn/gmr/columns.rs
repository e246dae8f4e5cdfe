//! The rows of a data matrix in blocks stored column by column, the layout
//! the EM and k-means kernels vectorise over.

use rayon::prelude::*;

use crate::matrix::RowMatrix;

/// Rows per parallel work item. Fixed (not derived from the thread count) so
/// the partial sums, and therefore every bit of the result, are the same
/// whatever the size of the rayon pool.
pub const CHUNK_ROWS: usize = 1024;

/// Rows per block of [`Columns`]: a block's data (`d` columns) and its
/// `K` log-densities stay in the L1 cache between the E-step's passes.
pub const BLOCK_ROWS: usize = 256;

/// Blocks per parallel work item.
const BLOCKS_PER_CHUNK: usize = CHUNK_ROWS / BLOCK_ROWS;

/// The training rows in blocks of [`BLOCK_ROWS`], each block stored column by
/// column (`x[j * BLOCK_ROWS + i]`) and the last one padded with zero rows,
/// so the E-step loops run across rows and vectorise.
pub struct Columns {
    pub data: Vec<f64>,
    pub n: usize,
    pub d: usize,
}

impl Columns {
    pub fn new(x: &RowMatrix) -> Self {
        let (n, d) = (x.n_rows(), x.n_cols());
        let blocks = n.div_ceil(BLOCK_ROWS);
        let mut data = vec![0.0; blocks * d * BLOCK_ROWS];
        for (i, row) in x.rows().enumerate() {
            let (b, r) = (i / BLOCK_ROWS, i % BLOCK_ROWS);
            let block = &mut data[b * d * BLOCK_ROWS..(b + 1) * d * BLOCK_ROWS];
            for (j, v) in row.iter().enumerate() {
                block[j * BLOCK_ROWS + r] = *v;
            }
        }
        Self { data, n, d }
    }

    /// Work items: the index of their first block and their blocks' data.
    pub fn chunks(&self) -> impl IndexedParallelIterator<Item = (usize, &[f64])> {
        self.data
            .par_chunks(BLOCKS_PER_CHUNK * self.d * BLOCK_ROWS)
            .enumerate()
            .map(|(c, data)| (c * BLOCKS_PER_CHUNK, data))
    }

    /// Real (not padding) rows of block `b`.
    pub fn valid(&self, b: usize) -> usize {
        (self.n - b * BLOCK_ROWS).min(BLOCK_ROWS)
    }
}
