//! The paper's figures from a reproduction: Figure 4 (the GMM over the data and
//! GMR along the reference circle), Figures 6/10/14 (test-set errors) and
//! Figure 15 (tracked trajectories against the reference).

use plotters::prelude::*;

use super::svg::{PALETTE, PlotError, Series, SeriesStyle, draw_legend, draw_xy};
use crate::control::{Circle as Reference, TrackingResult};
use crate::learn::model::{Fitted, IkModel};
use crate::matrix::RowMatrix;

/// One panel of a multi-panel figure.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

fn draw_err(title: &str) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Draw {
        title: title.to_string(),
        message: e.to_string(),
    }
}

/// Panels on a `(rows, cols)` grid as one SVG document of `size` pixels.
pub fn panels_svg(
    name: &str,
    size: (u32, u32),
    grid: (usize, usize),
    panels: &[Panel],
) -> Result<String, PlotError> {
    let err = draw_err(name);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let areas = root.split_evenly(grid);
        for (area, p) in areas.iter().zip(panels) {
            draw_xy(area, &p.title, &p.x_label, &p.y_label, &p.series)?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}

/// Figures 6, 10 and 14: the absolute error of every test prediction, one panel
/// per output. `abs_errors` is `n_test x d_out`.
pub fn test_errors_svg(
    method: &str,
    abs_errors: &RowMatrix,
    output_names: &[String],
) -> Result<String, PlotError> {
    let panels: Vec<Panel> = output_names
        .iter()
        .enumerate()
        .map(|(j, name)| Panel {
            title: format!("{method}: |prediction - truth| of {name} on the test set"),
            x_label: "test sample".into(),
            y_label: format!("|error| of {name} / deg"),
            series: vec![Series {
                name: name.clone(),
                points: (0..abs_errors.n_rows())
                    .map(|i| (i as f64, abs_errors.get(i, j)))
                    .collect(),
                style: SeriesStyle::Points(1),
            }],
        })
        .collect();
    panels_svg(
        &format!("{method} test errors"),
        (1000, 380 * output_names.len() as u32),
        (output_names.len(), 1),
        &panels,
    )
}

/// Figure 15: the reference circle and the tracked tip (measured and true) in
/// the y-z plane, one panel per method.
pub fn tracking_svg(title: &str, runs: &[(&str, &TrackingResult)]) -> Result<String, PlotError> {
    let yz = |pts: &[[f64; 3]]| pts.iter().map(|p| (p[1], p[2])).collect::<Vec<_>>();
    let panels: Vec<Panel> = runs
        .iter()
        .map(|(name, r)| Panel {
            title: format!(
                "{name}: RMSE {:.2} mm (tracker), {:.2} mm (true)",
                r.rmse_mm, r.rmse_true_mm
            ),
            x_label: "y / mm".into(),
            y_label: "z / mm".into(),
            series: vec![
                Series {
                    name: "reference".into(),
                    points: yz(&r.reference_mm),
                    style: SeriesStyle::Line,
                },
                Series {
                    name: "tip (tracker)".into(),
                    points: yz(&r.measured_mm),
                    style: SeriesStyle::Points(1),
                },
                Series {
                    name: "tip (true)".into(),
                    points: yz(&r.true_mm),
                    style: SeriesStyle::Line,
                },
            ],
        })
        .collect();
    let cols = 2;
    let rows = runs.len().div_ceil(cols);
    panels_svg(title, (1000, 480 * rows as u32), (rows, cols), &panels)
}

/// The GMR prediction along the reference circle: for phases `0..n` of one lap,
/// the circle point, the predicted commands and their standard deviations.
pub struct CircleGeneralization {
    pub phase_rad: Vec<f64>,
    pub mean: RowMatrix,
    pub std: RowMatrix,
}

/// Queries `model` at `n` points of one lap of `circle`.
pub fn generalize_along(model: &IkModel, circle: &Reference, n: usize) -> CircleGeneralization {
    let d = model.output_columns().len();
    let mut mean = RowMatrix::zeros(n, d);
    let mut std = RowMatrix::zeros(n, d);
    let mut phase_rad = Vec::with_capacity(n);
    for i in 0..n {
        let frac = i as f64 / n as f64;
        let p = circle.target(frac * circle.period_s());
        phase_rad.push(frac * std::f64::consts::TAU);
        // A model that cannot take this query leaves zeros; the band then shows nothing.
        let _ = model.predict(&p, mean.row_mut(i));
        let _ = model.predict_std(&p, std.row_mut(i));
    }
    CircleGeneralization {
        phase_rad,
        mean,
        std,
    }
}

/// The 2-sigma ellipse of a 2x2 covariance `[[a, b], [b, c]]` around `center`, as a closed polyline.
fn ellipse(center: (f64, f64), a: f64, b: f64, c: f64) -> Vec<(f64, f64)> {
    // Eigen-decomposition of the symmetric 2x2 matrix.
    let tr = 0.5 * (a + c);
    let disc = (0.25 * (a - c).powi(2) + b * b).sqrt();
    let (l1, l2) = ((tr + disc).max(0.0), (tr - disc).max(0.0));
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let (ca, sa) = (angle.cos(), angle.sin());
    (0..=64)
        .map(|i| {
            let t = i as f64 / 64.0 * std::f64::consts::TAU;
            let (u, v) = (2.0 * l1.sqrt() * t.cos(), 2.0 * l2.sqrt() * t.sin());
            (center.0 + ca * u - sa * v, center.1 + sa * u + ca * v)
        })
        .collect()
}

/// Figure 4: left, the training tips in the y-z plane with the 2-sigma ellipses
/// and centres of the GMM's components (their y-z marginals); right, the GMR
/// commands along the reference circle with a ±2 sigma band.
/// `train_inputs` is `n x 3` (x, y, z in mm).
pub fn figure4_svg(
    model: &IkModel,
    train_inputs: &RowMatrix,
    circle: &Reference,
) -> Result<String, PlotError> {
    let name = "Figure 4";
    let err = draw_err(name);
    let Fitted::Gmr(gmr) = model.fitted() else {
        return Err(PlotError::Draw {
            title: name.into(),
            message: format!("needs a GMR model, got {}", model.kind()),
        });
    };
    let gmm = gmr.gmm();
    let s = model.input_scaler();
    let raw = |j: usize, z: f64| s.min[j] + (z + 1.0) * 0.5 * (s.max[j] - s.min[j]);
    let scale = |j: usize| 0.5 * (s.max[j] - s.min[j]);
    let mut ellipses = Vec::new();
    let mut centers = Vec::new();
    for (mu, cov) in gmm.means().iter().zip(gmm.covariances()) {
        let c = (raw(1, mu[1]), raw(2, mu[2]));
        centers.push(c);
        ellipses.push(ellipse(
            c,
            cov[(1, 1)] * scale(1).powi(2),
            cov[(1, 2)] * scale(1) * scale(2),
            cov[(2, 2)] * scale(2).powi(2),
        ));
    }
    let along = generalize_along(model, circle, 200);
    let stride = train_inputs.n_rows().div_ceil(4000).max(1);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (1200, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let halves = root.split_evenly((1, 2));
        // Left: data and components.
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for r in train_inputs.rows().step_by(stride) {
            lo = (lo.0.min(r[1]), lo.1.min(r[2]));
            hi = (hi.0.max(r[1]), hi.1.max(r[2]));
        }
        for p in ellipses.iter().flatten() {
            lo = (lo.0.min(p.0), lo.1.min(p.1));
            hi = (hi.0.max(p.0), hi.1.max(p.1));
        }
        let mut chart = ChartBuilder::on(&halves[0])
            .caption(
                format!(
                    "GMM with {} components (y-z marginals, 2 sigma)",
                    gmm.n_components()
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(lo.0 - 2.0..hi.0 + 2.0, lo.1 - 2.0..hi.1 + 2.0)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("y / mm")
            .y_desc("z / mm")
            .draw()
            .map_err(|e| err(&e))?;
        chart
            .draw_series(
                train_inputs
                    .rows()
                    .step_by(stride)
                    .map(|r| Circle::new((r[1], r[2]), 1, PALETTE[2].mix(0.35).filled())),
            )
            .map_err(|e| err(&e))?
            .label("training tips")
            .legend(|(x, y)| Circle::new((x + 7, y), 3, PALETTE[2].filled()));
        for e in &ellipses {
            chart
                .draw_series(LineSeries::new(
                    e.iter().copied(),
                    PALETTE[0].stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
        }
        chart
            .draw_series(
                centers
                    .iter()
                    .map(|&c| Cross::new(c, 5, BLACK.stroke_width(2))),
            )
            .map_err(|e| err(&e))?
            .label("component means")
            .legend(|(x, y)| Cross::new((x + 7, y), 4, BLACK.stroke_width(2)));
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, name)?;
        // Right: commands along the circle with their band.
        let d = model.output_columns().len();
        let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..along.mean.n_rows() {
            for j in 0..d {
                ylo = ylo.min(along.mean.get(i, j) - 2.0 * along.std.get(i, j));
                yhi = yhi.max(along.mean.get(i, j) + 2.0 * along.std.get(i, j));
            }
        }
        let mut chart = ChartBuilder::on(&halves[1])
            .caption(
                "GMR along the 60 mm reference circle (±2 sigma)",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..std::f64::consts::TAU, ylo - 1.0..yhi + 1.0)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("phase on the circle / rad")
            .y_desc("command / deg")
            .draw()
            .map_err(|e| err(&e))?;
        for j in 0..d {
            let c = PALETTE[j % PALETTE.len()];
            let upper = (0..along.mean.n_rows()).map(|i| {
                (
                    along.phase_rad[i],
                    along.mean.get(i, j) + 2.0 * along.std.get(i, j),
                )
            });
            let lower = (0..along.mean.n_rows()).rev().map(|i| {
                (
                    along.phase_rad[i],
                    along.mean.get(i, j) - 2.0 * along.std.get(i, j),
                )
            });
            chart
                .draw_series(std::iter::once(Polygon::new(
                    upper.chain(lower).collect::<Vec<_>>(),
                    c.mix(0.2).filled(),
                )))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(
                    (0..along.mean.n_rows()).map(|i| (along.phase_rad[i], along.mean.get(i, j))),
                    c.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(model.output_columns()[j].clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, name)?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_of_a_diagonal_covariance_has_two_sigma_semi_axes() {
        let e = ellipse((1.0, -1.0), 4.0, 0.0, 1.0);
        let max_dx = e.iter().map(|p| (p.0 - 1.0).abs()).fold(0.0, f64::max);
        let max_dy = e.iter().map(|p| (p.1 + 1.0).abs()).fold(0.0, f64::max);
        assert!((max_dx - 4.0).abs() < 1e-9, "{max_dx}");
        assert!((max_dy - 2.0).abs() < 0.01, "{max_dy}");
    }
}
