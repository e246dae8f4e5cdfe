//! The selection curves (the paper's Figures 7, 11 and 12): the validation
//! accuracy of every output against the swept hyperparameter, with its spread
//! over repeated seeds where there is one and the chosen value marked, and
//! for the GMM a second panel with BIC and AIC. The training accuracy is not
//! drawn: a flexible learner fits its training rows almost perfectly at every
//! value, so it says nothing about the choice.

use super::svg::{Axes, Axis, PALETTE, PlotError, Series, SeriesStyle, grid_svg};

use crate::learn::select::Sweep;

/// Draws `sweep` as an SVG document.
pub fn selection_svg(sweep: &Sweep, output_names: &[String]) -> Result<String, PlotError> {
    let name = format!("selection curve ({})", sweep.parameter);
    let p = sweep.parameter;
    let chosen = sweep.best as f64;
    let mut acc = Vec::new();
    let spread = sweep
        .points
        .iter()
        .any(|pt| pt.validation_accuracy_std_pct.iter().any(|s| *s > 0.0));
    for (j, out) in output_names.iter().enumerate() {
        let c = PALETTE[j % PALETTE.len()];
        let mean = |pt: &crate::learn::select::SweepPoint| pt.validation_accuracy_pct[j];
        let sd = |pt: &crate::learn::select::SweepPoint| {
            pt.validation_accuracy_std_pct
                .get(j)
                .copied()
                .unwrap_or(0.0)
        };
        if spread {
            let upper = sweep
                .points
                .iter()
                .map(|pt| (pt.value as f64, mean(pt) + sd(pt)));
            let lower = sweep
                .points
                .iter()
                .rev()
                .map(|pt| (pt.value as f64, mean(pt) - sd(pt)));
            acc.push(
                Series::new(
                    if j == 0 { "±1 sd over seeds" } else { "" },
                    upper.chain(lower).collect(),
                    SeriesStyle::Band,
                )
                .color(c),
            );
        }
        acc.push(
            Series::new(
                format!("{out} (validation)"),
                sweep
                    .points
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
                sweep
                    .points
                    .iter()
                    .filter(|pt| pt.value == sweep.best)
                    .map(|pt| (chosen, mean(pt)))
                    .collect(),
                SeriesStyle::Marker,
            )
            .color(c),
        );
    }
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
