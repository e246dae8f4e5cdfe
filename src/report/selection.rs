//! The selection curves (the paper's Figures 7, 11 and 12): accuracy of every
//! output against the swept hyperparameter, and BIC/AIC for the GMM.

use plotters::prelude::*;

use super::svg::{PALETTE as COLORS, PlotError, draw_legend};

use crate::learn::select::Sweep;

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let pad = ((hi - lo) * 0.08).max(1e-6);
    (lo - pad, hi + pad)
}

/// Draws `sweep` as an SVG document: training (dashed) and validation (solid)
/// accuracy per output with the chosen value marked; for the GMM a second panel
/// with BIC and AIC.
pub fn selection_svg(sweep: &Sweep, output_names: &[String]) -> Result<String, PlotError> {
    let name = format!("selection curve ({})", sweep.parameter);
    let err = |e: &dyn std::fmt::Display| PlotError::Draw {
        title: name.clone(),
        message: e.to_string(),
    };
    let has_ic = sweep.points.iter().all(|p| p.bic.is_some());
    let mut svg = String::new();
    {
        let height = if has_ic { 760 } else { 420 };
        let root = SVGBackend::with_string(&mut svg, (760, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let panels = if has_ic {
            root.split_evenly((2, 1))
        } else {
            vec![root.clone()]
        };
        let xs: Vec<f64> = sweep.points.iter().map(|p| p.value as f64).collect();
        let (x_lo, x_hi) = padded(xs[0], xs[xs.len() - 1]);
        let accs = sweep
            .points
            .iter()
            .flat_map(|p| {
                p.validation_accuracy_pct
                    .iter()
                    .chain(&p.train_accuracy_pct)
            })
            .copied();
        let (a_lo, a_hi) = accs.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
        let (a_lo, a_hi) = padded(a_lo, a_hi);
        let mut chart = ChartBuilder::on(&panels[0])
            .caption(
                format!(
                    "Prediction accuracy vs {} (chosen: {})",
                    sweep.parameter, sweep.best
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x_lo..x_hi, a_lo..a_hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(sweep.parameter)
            .y_desc("accuracy %")
            .draw()
            .map_err(|e| err(&e))?;
        for (j, out) in output_names.iter().enumerate() {
            let c = COLORS[j % COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    sweep
                        .points
                        .iter()
                        .map(|p| (p.value as f64, p.validation_accuracy_pct[j])),
                    c.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(format!("{out} (validation)"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            chart
                .draw_series(DashedLineSeries::new(
                    sweep
                        .points
                        .iter()
                        .map(|p| (p.value as f64, p.train_accuracy_pct[j])),
                    6,
                    4,
                    c.stroke_width(1),
                ))
                .map_err(|e| err(&e))?
                .label(format!("{out} (training)"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(1))
                });
            chart
                .draw_series(
                    sweep
                        .points
                        .iter()
                        .filter(|p| p.value == sweep.best)
                        .map(|p| {
                            Circle::new(
                                (p.value as f64, p.validation_accuracy_pct[j]),
                                5,
                                c.filled(),
                            )
                        }),
                )
                .map_err(|e| err(&e))?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerRight, &name)?;
        if has_ic {
            let ics: Vec<(f64, f64, f64)> = sweep
                .points
                .iter()
                .map(|p| (p.value as f64, p.bic.unwrap_or(0.0), p.aic.unwrap_or(0.0)))
                .collect();
            let (lo, hi) = ics
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &(_, b, a)| {
                    (l.min(b).min(a), h.max(b).max(a))
                });
            let (lo, hi) = padded(lo, hi);
            let mut chart = ChartBuilder::on(&panels[1])
                .caption(
                    "Information criteria of the joint GMM (lower is better)",
                    ("sans-serif", 18),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(80)
                .build_cartesian_2d(x_lo..x_hi, lo..hi)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc(sweep.parameter)
                .y_desc("criterion")
                .draw()
                .map_err(|e| err(&e))?;
            for (label, idx, c) in [("BIC", 1usize, COLORS[0]), ("AIC", 2, COLORS[1])] {
                chart
                    .draw_series(LineSeries::new(
                        ics.iter().map(|t| (t.0, if idx == 1 { t.1 } else { t.2 })),
                        c.stroke_width(2),
                    ))
                    .map_err(|e| err(&e))?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
            }
            draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, &name)?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}
