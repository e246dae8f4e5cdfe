//! The paper's Figure 3: a collected dataset, the tip positions in 3-D (as
//! three orthogonal projections) and the servo commands.

use plotters::prelude::*;

use super::svg::{PlotError, Series, SeriesStyle, draw_xy};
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
    let pts = |a: &[f64], b: &[f64], name: &str| Series {
        name: name.to_string(),
        points: a
            .iter()
            .copied()
            .zip(b.iter().copied())
            .step_by(stride)
            .collect(),
        style: SeriesStyle::Points(1),
    };
    let draw_err = |e: &dyn std::fmt::Display| PlotError::Draw {
        title: "Figure 3".into(),
        message: e.to_string(),
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (1100, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(&e))?;
        let panels = root.split_evenly((2, 2));
        draw_xy(
            &panels[0],
            "Tip, top view (x-y)",
            "x / mm",
            "y / mm",
            &[pts(&x, &y, "measured tip")],
        )?;
        draw_xy(
            &panels[1],
            "Tip, side view (x-z)",
            "x / mm",
            "z / mm",
            &[pts(&x, &z, "measured tip")],
        )?;
        draw_xy(
            &panels[2],
            "Tip, front view (y-z)",
            "y / mm",
            "z / mm",
            &[pts(&y, &z, "measured tip")],
        )?;
        draw_xy(
            &panels[3],
            "Servo commands",
            "right / deg",
            "left / deg",
            &[pts(&r, &l, "commands")],
        )?;
        root.present().map_err(|e| draw_err(&e))?;
    }
    Ok(out)
}
