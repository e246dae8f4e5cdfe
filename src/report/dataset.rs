//! Any robot's time-ordered dataset drawn as Figure 3 is: the tip in three
//! orthogonal projections, and the commands, here each against the sample
//! number (so any count of actuators fits one panel), from columns named by
//! the caller.

use super::figure3::{Figure3Error, MAX_POINTS};
use super::svg::{Axes, Axis, Series, SeriesStyle, grid_svg};
use crate::dataset::Table;

/// Draws the tip columns `tip` (x, y, z) in three projections and every
/// column of `commands` against the sample number, as one 2 x 2 SVG. At
/// most [`MAX_POINTS`] samples are drawn, evenly strided, so every part of
/// a long recording shows.
pub fn dataset_svg<S: AsRef<str>>(
    table: &Table,
    tip: &[S; 3],
    commands: &[S],
) -> Result<String, Figure3Error> {
    let tip_cols = tip
        .iter()
        .map(|c| table.column(c.as_ref()))
        .collect::<Result<Vec<_>, _>>()?;
    let command_cols = commands
        .iter()
        .map(|c| table.column(c.as_ref()))
        .collect::<Result<Vec<_>, _>>()?;
    let stride = table.n_rows().div_ceil(MAX_POINTS).max(1);
    let pair = |a: &[f64], b: &[f64], name: &str, style| {
        let points = a
            .iter()
            .copied()
            .zip(b.iter().copied())
            .step_by(stride)
            .collect();
        Series::new(name, points, style)
    };
    let samples: Vec<f64> = (0..table.n_rows()).map(|i| i as f64).collect();
    let over_time: Vec<Series> = commands
        .iter()
        .zip(&command_cols)
        .map(|(name, c)| pair(&samples, c, name.as_ref(), SeriesStyle::Line))
        .collect();
    let name = |i: usize| tip[i].as_ref();
    let mut panels: Vec<(Axes, Vec<Series>)> = [(0, 1), (0, 2), (1, 2)]
        .into_iter()
        .map(|(a, b)| {
            let axes = Axes::new(
                format!("Tip, {} against {}", name(b), name(a)),
                Axis::linear(name(a)),
                Axis::linear(name(b)),
            )
            .equal();
            let tip = pair(
                &tip_cols[a],
                &tip_cols[b],
                "measured tip",
                SeriesStyle::Points(1),
            );
            (axes, vec![tip])
        })
        .collect();
    panels.push((
        Axes::new(
            "Commands over the samples",
            Axis::linear("sample").integer(),
            Axis::linear("command"),
        ),
        over_time,
    ));
    let out = grid_svg("dataset", (2, 2), &panels)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::matrix::RowMatrix;

    #[test]
    fn named_columns_are_drawn_and_a_missing_one_is_named() {
        let rows: Vec<[f64; 5]> = (0..50)
            .map(|i| {
                let t = i as f64 * 0.1;
                [t.cos(), t.sin(), t, 0.5 * t, -t]
            })
            .collect();
        let names = ["tip_x", "tip_y", "tip_z", "servo_1_mm", "servo_2_mm"];
        let t = Table::new(
            names.iter().map(|s| s.to_string()).collect(),
            RowMatrix::from_rows(5, &rows).unwrap(),
            "t.csv",
        );
        let svg = dataset_svg(
            &t,
            &["tip_x", "tip_y", "tip_z"],
            &["servo_1_mm", "servo_2_mm"],
        )
        .unwrap();
        for label in [
            "tip_z against tip_y",
            "servo_1_mm",
            "servo_2_mm",
            "Commands over",
        ] {
            assert!(svg.contains(label), "{label}");
        }
        let e = dataset_svg(&t, &["tip_x", "tip_y", "tip_w"], &["servo_1_mm"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("tip_w"), "{e}");
    }
}
