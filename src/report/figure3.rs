//! The paper's Figure 3: a collected dataset, the tip positions in 3-D (as
//! three orthogonal projections, each with equal scale on its two axes) and
//! the servo commands.

use super::svg::{Axes, Axis, PlotError, Series, SeriesStyle, grid_svg};
use crate::dataset::{DatasetError, Table};

/// Why Figure 3 could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum Figure3Error {
    #[error(transparent)]
    Data(#[from] DatasetError),
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// Dots drawn per panel at most.
pub const MAX_POINTS: usize = 5000;

/// Draws the tip projections (x-y, x-z, y-z) and the commands (right vs left)
/// of a table with the columns `collect` writes, as one 2 x 2 SVG.
pub fn figure3_svg(table: &Table) -> Result<String, Figure3Error> {
    let col = |n: &str| table.column(n);
    let (x, y, z) = (col("x_mm")?, col("y_mm")?, col("z_mm")?);
    let (r, l) = (col("right")?, col("left")?);
    // At most MAX_POINTS dots per panel keep the file small; the protocol's
    // samples are evenly spaced in time, so a stride keeps every sweep.
    let stride = table.n_rows().div_ceil(MAX_POINTS).max(1);
    let pts = |a: &[f64], b: &[f64]| {
        vec![Series::new(
            "",
            a.iter()
                .copied()
                .zip(b.iter().copied())
                .step_by(stride)
                .collect(),
            SeriesStyle::Points(1),
        )]
    };
    let mm = |a: &str| Axis::linear(format!("{a} / mm"));
    let panels = [
        (
            Axes::new("Tip, top view (x-y)", mm("x"), mm("y")).equal(),
            pts(&x, &y),
        ),
        (
            Axes::new("Tip, side view (x-z)", mm("x"), mm("z")).equal(),
            pts(&x, &z),
        ),
        (
            Axes::new("Tip, front view (y-z)", mm("y"), mm("z")).equal(),
            pts(&y, &z),
        ),
        (
            Axes::new(
                "Servo commands",
                Axis::linear("right / deg"),
                Axis::linear("left / deg"),
            ),
            pts(&r, &l),
        ),
    ];
    Ok(grid_svg("Figure 3", (2, 2), &panels)?)
}
