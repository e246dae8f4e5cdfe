//! The paper's figures from a reproduction: Figure 4 (the GMM over the data and
//! GMR along the reference circle), Figures 6, 10 and 14 (test-set errors and
//! their distribution) and Figure 15 (tracked trajectories against the
//! reference); [`predicted_vs_measured_svg`] for `evaluate --plot`.

use plotters::style::RGBColor;

use super::svg::{Axes, Axis, PALETTE, PlotError, Series, SeriesStyle, grid_svg};
use crate::control::{Circle as Reference, TrackingResult};
use crate::learn::model::{Fitted, IkModel};
use crate::matrix::RowMatrix;

/// The `q`-quantile (0 to 1) of sorted values, by linear interpolation.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + frac * (next - sorted[i])
}

/// Where the per-sample axis of an error plot ends: at three times the 90th
/// percentile, so the bulk fills the panel and only a tail of outliers (up
/// to a tenth of the samples) is drawn at the edge (`None`: nothing needs
/// clipping).
fn clip_limit(sorted: &[f64]) -> Option<f64> {
    let max = *sorted.last()?;
    let limit = 3.0 * quantile(sorted, 0.9);
    (limit > 0.0 && max > 1.05 * limit).then_some(limit)
}

/// The two panels of one output's errors: every sample on an axis clipped at
/// `clip_limit` with the clipped ones drawn as triangles at its top edge and
/// counted in the legend, and the empirical distribution of the errors on a
/// log axis, so both the bulk and the tail can be read, with the median and
/// the 95th percentile marked.
pub fn error_panels(name: &str, unit: &str, errors: &[f64]) -> [(Axes, Vec<Series>); 2] {
    let mut sorted: Vec<f64> = errors.iter().copied().filter(|e| e.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let limit = clip_limit(&sorted);
    let inside: Vec<(f64, f64)> = errors
        .iter()
        .enumerate()
        .filter(|(_, e)| limit.is_none_or(|l| **e <= l))
        .map(|(i, e)| ((i + 1) as f64, *e))
        .collect();
    let above: Vec<(f64, f64)> = errors
        .iter()
        .enumerate()
        .filter(|(_, e)| limit.is_some_and(|l| **e > l))
        .map(|(i, e)| ((i + 1) as f64, *e))
        .collect();
    let mut y = Axis::linear(format!("|error| / {unit}"));
    let mut samples = vec![Series::new("", inside, SeriesStyle::Points(2)).color(PALETTE[0])];
    if let Some(l) = limit {
        y = y.range(0.0, l);
        samples.push(
            Series::new(
                format!(
                    "{} above {:.2} (max {:.1})",
                    above.len(),
                    l,
                    sorted.last().copied().unwrap_or(0.0)
                ),
                above,
                SeriesStyle::Above(6),
            )
            .color(PALETTE[1]),
        );
    }
    let n = sorted.len() as f64;
    let ecdf: Vec<(f64, f64)> = sorted
        .iter()
        .enumerate()
        .map(|(i, e)| (*e, 100.0 * (i + 1) as f64 / n))
        .collect();
    let (median, p95) = (quantile(&sorted, 0.5), quantile(&sorted, 0.95));
    // A log axis has no place for zero: the curve starts above it, and the
    // legend says how many errors were exactly zero rather than hide them.
    let zeros = sorted.iter().filter(|e| **e == 0.0).count();
    let ecdf_name = if zeros > 0 {
        format!(
            "{zeros} of {} exactly 0 (not drawable on a log axis)",
            sorted.len()
        )
    } else {
        String::new()
    };
    let dist = vec![
        Series::new(ecdf_name, ecdf, SeriesStyle::Line).color(PALETTE[0]),
        Series::new(
            format!("median {median:.2}"),
            vec![(median, 0.0)],
            SeriesStyle::VLine,
        )
        .color(PALETTE[2]),
        Series::new(
            format!("95 % {p95:.2}"),
            vec![(p95, 0.0)],
            SeriesStyle::VLine,
        )
        .color(PALETTE[3]),
    ];
    [
        (
            Axes::new(
                format!("{name}: error per test sample"),
                Axis::linear("test sample").integer(),
                y,
            ),
            samples,
        ),
        (
            Axes::new(
                format!("{name}: distribution of |error|"),
                Axis::log(format!("|error| / {unit}")),
                Axis::linear("samples at or below / %").range(0.0, 100.0),
            ),
            dist,
        ),
    ]
}

/// Figures 6, 10 and 14: the absolute error of every test prediction and its
/// distribution ([`error_panels`]), one row per output. `abs_errors` is
/// `n_test x d_out`.
pub fn test_errors_svg(
    method: &str,
    abs_errors: &RowMatrix,
    output_names: &[String],
) -> Result<String, PlotError> {
    let panels: Vec<(Axes, Vec<Series>)> = output_names
        .iter()
        .enumerate()
        .flat_map(|(j, name)| error_panels(name, "deg", &abs_errors.column(j)))
        .collect();
    grid_svg(
        &format!("{method} test errors"),
        (output_names.len(), 2),
        &panels,
    )
}

/// `evaluate --plot`: for every output a row of three panels: predicted
/// against measured with the identity line, and the absolute errors as in
/// [`error_panels`]. `truth` and `predicted` are `n x d`.
pub fn predicted_vs_measured_svg(
    truth: &RowMatrix,
    predicted: &RowMatrix,
    output_names: &[String],
) -> Result<String, PlotError> {
    let mut panels = Vec::new();
    for (j, name) in output_names.iter().enumerate() {
        let (t, p) = (truth.column(j), predicted.column(j));
        let (lo, hi) = t
            .iter()
            .chain(&p)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        panels.push((
            Axes::new(
                format!("{name}: predicted vs measured"),
                Axis::linear(format!("measured {name}")),
                Axis::linear(format!("predicted {name}")),
            )
            .equal(),
            vec![
                Series::new(
                    "",
                    t.iter().copied().zip(p.iter().copied()).collect(),
                    SeriesStyle::Points(2),
                )
                .color(PALETTE[0]),
                Series::new(
                    "predicted = measured",
                    vec![(lo, lo), (hi, hi)],
                    SeriesStyle::Dashed,
                )
                .color(PALETTE[1]),
            ],
        ));
        let errors: Vec<f64> = t.iter().zip(&p).map(|(a, b)| (a - b).abs()).collect();
        let [a, b] = error_panels(name, "output unit", &errors);
        panels.push(a);
        panels.push(b);
    }
    grid_svg("predicted vs measured", (output_names.len(), 3), &panels)
}

/// Figure 15 and `track --plot`: the reference and the tracked tip (measured
/// and true) in the y-z plane with equal scale, one panel per run, two per row.
pub fn tracking_svg(title: &str, runs: &[(&str, &TrackingResult)]) -> Result<String, PlotError> {
    let yz = |pts: &[[f64; 3]]| pts.iter().map(|p| (p[1], p[2])).collect::<Vec<_>>();
    let panels: Vec<(Axes, Vec<Series>)> = runs
        .iter()
        .map(|(name, r)| {
            (
                Axes::new(
                    format!(
                        "{name}: RMSE {:.2} mm, true tip {:.2} mm",
                        r.rmse_mm, r.rmse_true_mm
                    ),
                    Axis::linear("y / mm"),
                    Axis::linear("z / mm"),
                )
                .equal(),
                vec![
                    Series::new("tip (tracker)", yz(&r.measured_mm), SeriesStyle::Points(1))
                        .color(PALETTE[0]),
                    Series::new("tip (true)", yz(&r.true_mm), SeriesStyle::Line).color(PALETTE[2]),
                    Series::new("reference", yz(&r.reference_mm), SeriesStyle::Line)
                        .color(PALETTE[1]),
                ],
            )
        })
        .collect();
    let cols = runs.len().clamp(1, 2);
    let rows = runs.len().div_ceil(cols);
    grid_svg(title, (rows, cols), &panels)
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

/// Figure 4: left, the training tips in the y-z plane (equal scale) with the
/// 2-sigma ellipses and centres of the GMM's components (their y-z
/// marginals); right, the GMR commands along the reference circle with a
/// ±2 sigma band. `train_inputs` is `n x 3` (x, y, z in mm).
pub fn figure4_svg(
    model: &IkModel,
    train_inputs: &RowMatrix,
    circle: &Reference,
) -> Result<String, PlotError> {
    let name = "Figure 4";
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
    let stride = train_inputs.n_rows().div_ceil(4000).max(1);
    let mut left = vec![
        Series::new(
            "training tips",
            train_inputs
                .rows()
                .step_by(stride)
                .map(|r| (r[1], r[2]))
                .collect(),
            SeriesStyle::Points(1),
        )
        .color(PALETTE[2]),
    ];
    let mut centers = Vec::new();
    for (i, (mu, cov)) in gmm.means().iter().zip(gmm.covariances()).enumerate() {
        let c = (raw(1, mu[1]), raw(2, mu[2]));
        centers.push(c);
        let e = ellipse(
            c,
            cov[(1, 1)] * scale(1).powi(2),
            cov[(1, 2)] * scale(1) * scale(2),
            cov[(2, 2)] * scale(2).powi(2),
        );
        let label = if i == 0 { "2σ ellipses" } else { "" };
        left.push(Series::new(label, e, SeriesStyle::Line).color(PALETTE[0]));
    }
    left.push(
        Series::new("component means", centers, SeriesStyle::Marker).color(RGBColor(0, 0, 0)),
    );
    let along = generalize_along(model, circle, 200);
    let n = along.mean.n_rows();
    let mut right = Vec::new();
    for (j, out) in model.output_columns().iter().enumerate() {
        let c = PALETTE[j % PALETTE.len()];
        let at = |i: usize, k: f64| {
            (
                along.phase_rad[i],
                along.mean.get(i, j) + k * along.std.get(i, j),
            )
        };
        let band: Vec<(f64, f64)> = (0..n)
            .map(|i| at(i, 2.0))
            .chain((0..n).rev().map(|i| at(i, -2.0)))
            .collect();
        right.push(Series::new("", band, SeriesStyle::Band).color(c));
        right.push(
            Series::new(
                out.clone(),
                (0..n).map(|i| at(i, 0.0)).collect(),
                SeriesStyle::Line,
            )
            .color(c),
        );
    }
    grid_svg(
        name,
        (1, 2),
        &[
            (
                Axes::new(
                    format!("GMM, K = {} (y-z marginals)", gmm.n_components()),
                    Axis::linear("y / mm"),
                    Axis::linear("z / mm"),
                )
                .equal(),
                left,
            ),
            (
                Axes::new(
                    "GMR along the circle, ±2σ",
                    Axis::linear("phase on the circle / rad"),
                    Axis::linear("command / deg"),
                ),
                right,
            ),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::svg::Scale;

    /// Figure 10: a log axis cannot show an error of exactly zero; the
    /// distribution panel says how many there were instead of dropping them.
    #[test]
    fn the_log_distribution_counts_the_exact_zeros_it_cannot_show() {
        let errors = [0.0, 0.5, 0.0, 1.5, 2.0, 0.0, 0.25, 3.0, 1.0, 0.75];
        let [_, (axes, dist)] = error_panels("right", "deg", &errors);
        assert_eq!(axes.x.scale, Scale::Log10);
        let says = dist
            .iter()
            .chain(std::iter::once(&Series::new(
                axes.title.clone(),
                vec![],
                SeriesStyle::Line,
            )))
            .any(|s| s.name.contains("3 of 10") && s.name.contains("exactly 0"));
        assert!(
            says,
            "{:?}",
            dist.iter().map(|s| &s.name).collect::<Vec<_>>()
        );
        let [_, (axes, dist)] = error_panels("right", "deg", &errors[1..2]);
        assert!(
            !axes.title.contains("exactly 0") && dist.iter().all(|s| !s.name.contains("exactly 0")),
            "no note without zeros"
        );
    }

    #[test]
    fn ellipse_of_a_diagonal_covariance_has_two_sigma_semi_axes() {
        let e = ellipse((1.0, -1.0), 4.0, 0.0, 1.0);
        let max_dx = e.iter().map(|p| (p.0 - 1.0).abs()).fold(0.0, f64::max);
        let max_dy = e.iter().map(|p| (p.1 + 1.0).abs()).fold(0.0, f64::max);
        assert!((max_dx - 4.0).abs() < 1e-9, "{max_dx}");
        assert!((max_dy - 2.0).abs() < 0.01, "{max_dy}");
    }

    #[test]
    fn outliers_are_clipped_counted_and_the_distribution_keeps_them() {
        // 95 errors near 1 and five outliers at 80: the per-sample axis ends
        // near the bulk, the five are counted, the distribution reaches 80.
        let mut errors: Vec<f64> = (0..95).map(|i| 0.5 + f64::from(i) / 95.0).collect();
        errors.extend([80.0; 5]);
        let [(axes, samples), (_, dist)] = error_panels("left", "deg", &errors);
        let (_, hi) = axes.y.range.expect("clipped");
        assert!(hi < 5.0, "{hi}");
        assert!(
            samples[1].name.starts_with("5 above"),
            "{}",
            samples[1].name
        );
        assert_eq!(samples[1].points.len(), 5);
        assert_eq!(samples[0].points.len(), 95);
        assert_eq!(dist[0].points.last(), Some(&(80.0, 100.0)));
        // Without outliers nothing is clipped.
        let [(axes, samples), _] = error_panels("left", "deg", &errors[..95]);
        assert!(axes.y.range.is_none() && samples.len() == 1);
    }

    #[test]
    fn quantiles_interpolate() {
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.5), 3.0);
        assert_eq!(quantile(&[0.0, 10.0], 0.95), 9.5);
    }
}
