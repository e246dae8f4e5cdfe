//! The selection curves (the paper's Figures 7, 11 and 12): the validation
//! accuracy of every output against the swept hyperparameter, with its spread
//! over repeated seeds where there is one and the chosen value marked, and
//! for the GMM a second panel with BIC and AIC. The training accuracy is not
//! drawn: a flexible learner fits its training rows almost perfectly at every
//! value, so it says nothing about the choice.

use super::svg::{Axes, Axis, PALETTE, PlotError, Series, SeriesStyle, grid_svg};

use crate::learn::select::{Sweep, SweepPoint};

/// The validation accuracy of each output against the swept value, its
/// spread over seeds as a band where there is one, and the chosen value's dot.
fn accuracy_series(points: &[SweepPoint], best: usize, output_names: &[String]) -> Vec<Series> {
    let chosen = best as f64;
    let mut acc = Vec::new();
    let spread = points
        .iter()
        .any(|pt| pt.validation_accuracy_std_pct.iter().any(|s| *s > 0.0));
    for (j, out) in output_names.iter().enumerate() {
        let c = PALETTE[j % PALETTE.len()];
        let mean = |pt: &SweepPoint| pt.validation_accuracy_pct[j];
        let sd = |pt: &SweepPoint| {
            pt.validation_accuracy_std_pct
                .get(j)
                .copied()
                .unwrap_or(0.0)
        };
        if spread {
            let upper = points.iter().map(|pt| (pt.value as f64, mean(pt) + sd(pt)));
            let lower = points
                .iter()
                .rev()
                .map(|pt| (pt.value as f64, mean(pt) - sd(pt)));
            acc.push(
                Series::new(
                    // Each output's band its own swatch in its colour.
                    format!("{out} ±1 sd over seeds"),
                    upper.chain(lower).collect(),
                    SeriesStyle::Band,
                )
                .color(c),
            );
        }
        acc.push(
            Series::new(
                format!("{out} (validation)"),
                points
                    .iter()
                    .map(|pt| (pt.value as f64, mean(pt)))
                    .collect(),
                SeriesStyle::Line,
            )
            .color(c),
        );
        acc.push(
            Series::new(
                "",
                points
                    .iter()
                    .filter(|pt| pt.value == best)
                    .map(|pt| (chosen, mean(pt)))
                    .collect(),
                SeriesStyle::Marker,
            )
            .color(c),
        );
    }
    acc
}

/// Draws `sweep` as an SVG document.
pub fn selection_svg(sweep: &Sweep, output_names: &[String]) -> Result<String, PlotError> {
    let name = format!("selection curve ({})", sweep.parameter);
    let p = sweep.parameter;
    let chosen = sweep.best as f64;
    let mut acc = accuracy_series(&sweep.points, sweep.best, output_names);
    let chosen_line = || {
        Series::new(
            format!("chosen {p} = {}", sweep.best),
            vec![(chosen, 0.0)],
            SeriesStyle::VLine,
        )
        .color(plotters::style::RGBColor(0, 0, 0))
    };
    acc.push(chosen_line());
    let x_axis = || Axis::linear(p).integer();
    let mut panels = vec![(
        Axes::new(
            format!("Validation accuracy vs {p}"),
            x_axis(),
            Axis::linear("accuracy / %"),
        ),
        acc,
    )];
    if sweep
        .points
        .iter()
        .all(|pt| pt.bic.is_some() && pt.aic.is_some())
    {
        let curve = |f: fn(&crate::learn::select::SweepPoint) -> Option<f64>| {
            sweep
                .points
                .iter()
                .filter_map(|pt| Some((pt.value as f64, f(pt)?)))
                .collect::<Vec<_>>()
        };
        panels.push((
            Axes::new(
                "Information criteria (lower is better)",
                x_axis(),
                Axis::linear("criterion"),
            ),
            vec![
                Series::new("BIC", curve(|pt| pt.bic), SeriesStyle::Line).color(PALETTE[0]),
                Series::new("AIC", curve(|pt| pt.aic), SeriesStyle::Dashed).color(PALETTE[1]),
                chosen_line(),
            ],
        ));
    }
    grid_svg(&name, (panels.len(), 1), &panels)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(value: usize, acc: [f64; 2], sd: [f64; 2]) -> SweepPoint {
        SweepPoint {
            value,
            train_accuracy_pct: acc.to_vec(),
            validation_accuracy_pct: acc.to_vec(),
            validation_accuracy_std_pct: sd.to_vec(),
            validation_tip_accuracy_pct: None,
            bic: None,
            aic: None,
            ridge: None,
            fit_time_s: 0.0,
        }
    }

    /// Figure 12: each output's spread band has a legend swatch of its own
    /// colour (a band whose colour no swatch shows reads as the wrong output's).
    #[test]
    fn every_band_colour_has_a_legend_swatch_of_that_colour() {
        let points = [
            point(5, [90.0, 85.0], [1.0, 2.0]),
            point(10, [95.0, 92.0], [0.5, 1.0]),
        ];
        let names = ["right".to_string(), "left".to_string()];
        let series = accuracy_series(&points, 10, &names);
        let bands: Vec<&Series> = series
            .iter()
            .filter(|s| s.style == SeriesStyle::Band)
            .collect();
        assert_eq!(bands.len(), 2, "one band per output");
        for b in &bands {
            assert!(
                bands
                    .iter()
                    .any(|named| !named.name.is_empty() && named.color == b.color),
                "a band of colour {:?} has no legend swatch of its colour",
                b.color
            );
        }
        assert_ne!(bands[0].color, bands[1].color);
    }
}
