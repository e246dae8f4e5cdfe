//! Panels of scatter, line and band series with axes and a legend, drawn by
//! plotters into SVG. Every figure of the report is made of these panels, so
//! the rules a reader relies on live here once:
//!
//! - **Text reads in print.** A panel is [`PANEL_W`] pixels wide and is meant
//!   to be printed one journal column wide (85 mm); text is [`TEXT_PX`] to
//!   [`TITLE_PX`] pixels, 8 to 9 pt at that width ([`printed_pt`]).
//! - **Legends never cover data.** They sit in a strip above the plotting area,
//!   outside it, wrapped over as many rows as their labels need.
//! - **Spatial axes have equal scale** ([`Axes::equal_aspect`]): a circle stays a circle.
//! - **Ticks say what they are.** Integer axes print `200`, not `200.0`; a
//!   [`Scale::Log10`] axis places its ticks at decades (with 2x and 5x where
//!   the range is short) and prints the values, not their logarithms.
//!
//! ```
//! use tendon_ik::report::svg::{plot_xy, Series, SeriesStyle};
//! let s = Series::new("line", vec![(0.0, 0.0), (1.0, 2.0)], SeriesStyle::Line);
//! let svg = plot_xy("demo", "x", "y", &[s], (400, 300)).unwrap();
//! assert!(svg.starts_with("<svg") && svg.contains("demo"));
//! ```

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::dataset::io::format_number;

/// Width of one panel in pixels: the width of one printed journal column.
pub const PANEL_W: u32 = 560;
/// Height of one panel in pixels.
pub const PANEL_H: u32 = 420;
/// Tick labels and legend text, in pixels.
pub const TEXT_PX: f64 = 19.0;
/// Axis descriptions, in pixels.
pub const LABEL_PX: f64 = 20.0;
/// Panel titles, in pixels.
pub const TITLE_PX: f64 = 21.0;
/// The printed column a panel is sized for, in millimetres.
pub const COLUMN_MM: f64 = 85.0;

/// The printed size in points of text `px` pixels high in a panel `panel_w`
/// pixels wide, when the panel is printed [`COLUMN_MM`] wide.
pub fn printed_pt(px: f64, panel_w: u32) -> f64 {
    px / f64::from(panel_w) * COLUMN_MM / (25.4 / 72.0)
}

/// A font of `px` pixels. plotters' SVG backend writes `font-size` as the
/// requested size divided by 1.24, so the request is scaled up by as much.
fn font(px: f64) -> TextStyle<'static> {
    ("sans-serif", px * 1.24).into_font().into()
}

/// Estimated width in pixels of `text` at `px`: an average sans-serif glyph
/// is a little over half an em wide.
pub fn text_width(text: &str, px: f64) -> f64 {
    text.chars().count() as f64 * px * 0.58
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SeriesStyle {
    Line,
    /// A thinner dashed line.
    Dashed,
    /// Dots of this radius in pixels.
    Points(u32),
    /// Upward triangles of this size: values past the top of a clipped axis,
    /// drawn at its edge.
    Above(u32),
    /// A filled region: the points run along its upper edge and back along its lower.
    Band,
    /// Large dots marking chosen values.
    Marker,
    /// A vertical dashed line at the `x` of each point, spanning the y range.
    VLine,
}

/// One named series of `(x, y)` points; an empty name keeps it out of the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
    /// Its colour; `None` takes the palette's colour at the series' position.
    pub color: Option<RGBColor>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: SeriesStyle) -> Self {
        Self {
            name: name.into(),
            points,
            style,
            color: None,
        }
    }

    /// The same series in `color`.
    pub fn color(mut self, color: RGBColor) -> Self {
        self.color = Some(color);
        self
    }
}

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    Linear,
    /// Logarithmic; values at or below zero are not drawn.
    Log10,
}

/// One axis: its description, scale, whether its values are whole numbers
/// and an optional fixed range.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub label: String,
    pub scale: Scale,
    pub integer: bool,
    pub range: Option<(f64, f64)>,
}

impl Axis {
    pub fn linear(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            scale: Scale::Linear,
            integer: false,
            range: None,
        }
    }

    pub fn log(label: impl Into<String>) -> Self {
        Self {
            scale: Scale::Log10,
            ..Self::linear(label)
        }
    }

    /// Ticks only at whole numbers, printed without decimals.
    pub fn integer(mut self) -> Self {
        self.integer = true;
        self
    }

    /// A fixed range instead of one fitted to the data.
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// A panel's title and axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Axes {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    /// One data unit is as long on both axes (spatial plots).
    pub equal_aspect: bool,
}

impl Axes {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Self {
            title: title.into(),
            x,
            y,
            equal_aspect: false,
        }
    }

    /// Equal scale on both axes.
    pub fn equal(mut self) -> Self {
        self.equal_aspect = true;
        self
    }
}

/// A plot that could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("plot '{title}': no finite points to draw")]
    NoData { title: String },
    #[error("plot '{title}': {message}")]
    Draw { title: String, message: String },
}

/// Colours cycled over the series.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// A value as the axis places it (log10 on a log axis); `None` if it cannot be drawn.
fn place(v: f64, scale: Scale) -> Option<f64> {
    match scale {
        Scale::Linear => v.is_finite().then_some(v),
        Scale::Log10 => (v.is_finite() && v > 0.0).then(|| v.log10()),
    }
}

/// The range of one axis over the placed values of `series`, padded by 5 %.
fn data_range(
    series: &[Series],
    axis: &Axis,
    is_y: bool,
    pick: impl Fn(&(f64, f64)) -> f64,
) -> Option<(f64, f64)> {
    if let Some((lo, hi)) = axis.range {
        return Some((place(lo, axis.scale)?, place(hi, axis.scale)?));
    }
    let (lo, hi) = series
        .iter()
        .filter(|s| !(is_y && matches!(s.style, SeriesStyle::VLine | SeriesStyle::Above(_))))
        .flat_map(|s| s.points.iter())
        .filter_map(|p| place(pick(p), axis.scale))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if lo > hi {
        return None;
    }
    let span = hi - lo;
    let d = if span > 0.0 {
        span * 0.05
    } else {
        (lo.abs() * 0.05).max(0.5)
    };
    Some((lo - d, hi + d))
}

/// "Nice" tick positions in `lo..=hi`: multiples of 1, 2 or 5 times a power of
/// ten, about `target` of them; whole numbers only when `integer`.
pub fn linear_ticks(lo: f64, hi: f64, target: usize, integer: bool) -> (Vec<f64>, f64) {
    let raw = (hi - lo) / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    // The nice steps from the one nearest `raw` down, so that at least three
    // ticks show however the range falls between them.
    let steps: Vec<f64> = [10.0, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1]
        .iter()
        .map(|m| m * mag)
        .map(|s| if integer { s.round().max(1.0) } else { s })
        .collect();
    let at = |step: f64| -> Vec<f64> {
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        (first..=last).map(|i| i as f64 * step).collect()
    };
    let start = steps.iter().rposition(|s| *s >= raw).unwrap_or(0);
    for &step in &steps[start..] {
        let ticks = at(step);
        if ticks.len() >= 3 || step == steps[steps.len() - 1] {
            return (ticks, step);
        }
    }
    let step = steps[start];
    (at(step), step)
}

/// Ticks of a log10 axis over placed values `lo..=hi` (log10 units): the
/// decades, and 2x and 5x between them where fewer than three decades show;
/// the light grid at every integer multiple.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let (d0, d1) = (lo.floor() as i32, hi.ceil() as i32);
    let inside = |v: &f64| *v >= lo - 1e-9 && *v <= hi + 1e-9;
    let decades: Vec<f64> = (d0..=d1).map(f64::from).filter(inside).collect();
    let multiples = |ms: &[f64]| -> Vec<f64> {
        (d0..=d1)
            .flat_map(|d| ms.iter().map(move |m| f64::from(d) + m.log10()))
            .filter(inside)
            .collect()
    };
    let bold = if decades.len() >= 3 {
        decades
    } else {
        multiples(&[1.0, 2.0, 5.0])
    };
    (bold, multiples(&[2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]))
}

/// A tick label: `step` decides the decimals of a linear axis; a log axis
/// prints the value, not its logarithm.
fn tick_label(v: f64, scale: Scale, step: f64) -> String {
    match scale {
        Scale::Log10 => {
            let value = 10f64.powf(v);
            // The ticks sit at 1, 2 or 5 times a power of ten; round away the
            // error of 10^log10.
            let mag = 10f64.powf(v.floor());
            let value = (value / mag).round() * mag;
            // Plain digits where they stay short, 1e6 and 1e-5 beyond.
            if (1e-4..1e6).contains(&value) {
                format_number(value)
            } else {
                format!("{value:e}")
            }
        }
        Scale::Linear => {
            let decimals = (-step.log10().floor()).max(0.0) as usize;
            let s = format!("{:.*}", decimals, v);
            if s.trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                // No "-0" or "-0.0" for a tick at zero.
                s.trim_start_matches('-').to_string()
            } else {
                s
            }
        }
    }
}

/// The ticks of one axis over placed values `lo..hi`: bold, light, labels.
fn axis_ticks(
    axis: &Axis,
    lo: f64,
    hi: f64,
    length_px: f64,
    spacing: f64,
) -> (Vec<f64>, Vec<f64>, Vec<String>) {
    match axis.scale {
        Scale::Log10 => {
            let (bold, light) = log_ticks(lo, hi);
            let labels = bold
                .iter()
                .map(|v| tick_label(*v, Scale::Log10, 1.0))
                .collect();
            (bold, light, labels)
        }
        Scale::Linear => {
            // About one tick per `spacing` px keeps labels apart.
            let target = ((length_px / spacing).round() as usize).clamp(3, 8);
            let (ticks, step) = linear_ticks(lo, hi, target, axis.integer);
            let labels = ticks
                .iter()
                .map(|v| tick_label(*v, Scale::Linear, step))
                .collect();
            (ticks, Vec::new(), labels)
        }
    }
}

/// An f64 axis with the tick positions given, not plotters' own: its labels
/// come from the formatter the panel sets.
struct Ticked {
    range: std::ops::Range<f64>,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Ranged for Ticked {
    type ValueType = f64;
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;

    fn range(&self) -> std::ops::Range<f64> {
        self.range.clone()
    }

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (lo, hi) = (self.range.start, self.range.end);
        let frac = (value - lo) / (hi - lo);
        limit.0 + (frac * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }
}

/// Legend entries laid out in rows no wider than `width`: `(row, x offset, series index)`.
fn legend_layout(series: &[Series], width: f64) -> (Vec<(usize, f64, usize)>, usize) {
    let mut out = Vec::new();
    let (mut row, mut x) = (0, 0.0);
    for (i, s) in series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.name.is_empty())
    {
        let w = legend_item_width(&s.name);
        if x > 0.0 && x + w > width {
            row += 1;
            x = 0.0;
        }
        out.push((row, x, i));
        x += w;
    }
    let rows = if out.is_empty() { 0 } else { row + 1 };
    (out, rows)
}

/// Swatch, gap, label and the space before the next item.
fn legend_item_width(name: &str) -> f64 {
    26.0 + 6.0 + text_width(name, TEXT_PX) + 18.0
}

const LEGEND_ROW_PX: f64 = TEXT_PX * 1.35;

/// Where the legend strip starts: below the margin and the title.
fn legend_top_px(title_h: f64, margin: f64) -> f64 {
    margin + title_h
}

fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    style: SeriesStyle,
    c: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match style {
        SeriesStyle::Line => area.draw(&PathElement::new(
            vec![(x, y), (x + 26, y)],
            c.stroke_width(3),
        )),
        SeriesStyle::Dashed | SeriesStyle::VLine => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 10, y)],
                c.stroke_width(2),
            ))?;
            area.draw(&PathElement::new(
                vec![(x + 16, y), (x + 26, y)],
                c.stroke_width(2),
            ))
        }
        SeriesStyle::Points(_) => area.draw(&Circle::new((x + 13, y), 4, c.filled())),
        SeriesStyle::Above(_) => area.draw(&TriangleMarker::new((x + 13, y), 6, c.filled())),
        SeriesStyle::Band => area.draw(&Rectangle::new(
            [(x, y - 7), (x + 26, y + 7)],
            c.mix(0.25).filled(),
        )),
        SeriesStyle::Marker => area.draw(&Circle::new((x + 13, y), 7, c.filled())),
    }
}

/// Draws one panel into `area` (a whole SVG or one cell of it): the title, a
/// legend strip above the plot when any series has a name, then the axes and
/// the series. Points that are not finite (or not positive on a log axis) are
/// left out.
pub fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    axes: &Axes,
    series: &[Series],
) -> Result<(), PlotError> {
    let title = axes.title.as_str();
    let err = |e: &dyn std::fmt::Display| PlotError::Draw {
        title: title.to_string(),
        message: e.to_string(),
    };
    let no_data = || PlotError::NoData {
        title: title.to_string(),
    };
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (f64::from(w), f64::from(h));
    let margin = 12.0;
    let title_h = TITLE_PX * 1.6;
    let (items, rows) = legend_layout(series, w - 2.0 * margin);
    let legend_h = rows as f64 * LEGEND_ROW_PX + if rows > 0 { 6.0 } else { 0.0 };
    let (mut xl, mut xh) = data_range(series, &axes.x, false, |p| p.0).ok_or_else(no_data)?;
    let (mut yl, mut yh) = data_range(series, &axes.y, true, |p| p.1).ok_or_else(no_data)?;
    let x_area = TEXT_PX * 1.5 + LABEL_PX * 1.6;
    // The y label area fits the widest tick label, found from a first pass of ticks.
    let plot_h = h - title_h - legend_h - x_area - 2.0 * margin;
    let (_, _, y_labels0) = axis_ticks(&axes.y, yl, yh, plot_h, 70.0);
    let widest = |labels: &[String]| {
        labels
            .iter()
            .map(|l| text_width(l, TEXT_PX))
            .fold(0.0, f64::max)
    };
    let y_area = widest(&y_labels0) + LABEL_PX * 1.6 + 14.0;
    let (_, plot_area) = area.split_vertically((legend_top_px(title_h, margin) + legend_h) as u32);
    let builder = || {
        let mut b = ChartBuilder::on(&plot_area);
        b.margin(margin as u32)
            .margin_top(4)
            .x_label_area_size(x_area as u32)
            .y_label_area_size(y_area as u32);
        b
    };
    // The plotting area's size in pixels, from a chart built with the data's
    // ranges and drawn on no further.
    let (plot_w, plot_h) = {
        let probe = builder()
            .build_cartesian_2d(xl..xh, yl..yh)
            .map_err(|e| err(&e))?;
        let (pw, ph) = probe.plotting_area().dim_in_pixel();
        (f64::from(pw), f64::from(ph))
    };
    if plot_w < 40.0 || plot_h < 40.0 {
        return Err(err(&"the panel is too small for its text"));
    }
    if axes.equal_aspect {
        let u = ((xh - xl) / plot_w).max((yh - yl) / plot_h);
        let (cx, cy) = (0.5 * (xl + xh), 0.5 * (yl + yh));
        (xl, xh) = (cx - 0.5 * u * plot_w, cx + 0.5 * u * plot_w);
        (yl, yh) = (cy - 0.5 * u * plot_h, cy + 0.5 * u * plot_h);
    }
    let (xb, xlight, x_labels) = axis_ticks(&axes.x, xl, xh, plot_w, 110.0);
    let (yb, ylight, y_labels) = axis_ticks(&axes.y, yl, yh, plot_h, 70.0);
    let label_of = |ticks: &[f64], labels: &[String], v: f64| {
        ticks
            .iter()
            .position(|t| (t - v).abs() <= 1e-9 * (1.0 + t.abs()))
            .map_or_else(String::new, |i| labels[i].clone())
    };
    let x_fmt = |v: &f64| label_of(&xb, &x_labels, *v);
    let y_fmt = |v: &f64| label_of(&yb, &y_labels, *v);

    area.draw(&Text::new(
        title.to_string(),
        ((w / 2.0) as i32, (margin + TITLE_PX * 0.2) as i32),
        font(TITLE_PX).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        )),
    ))
    .map_err(|e| err(&e))?;
    let legend_top = legend_top_px(title_h, margin);
    let legend_w = items
        .iter()
        .filter(|(r, _, _)| *r == 0)
        .map(|(_, x, i)| x + legend_item_width(&series[*i].name))
        .fold(0.0, f64::max);
    // Centred over the panel when one row is enough.
    let legend_left = if rows == 1 {
        ((w - legend_w) / 2.0).max(margin)
    } else {
        margin
    };
    for &(row, x, i) in &items {
        let s = &series[i];
        let c = s.color.unwrap_or(PALETTE[i % PALETTE.len()]);
        let y = (legend_top + (row as f64 + 0.5) * LEGEND_ROW_PX) as i32;
        let x = (legend_left + x) as i32;
        draw_swatch(area, (x, y), s.style, c).map_err(|e| err(&e))?;
        area.draw(&Text::new(
            s.name.clone(),
            (x + 32, y),
            font(TEXT_PX).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            )),
        ))
        .map_err(|e| err(&e))?;
    }
    let mut chart = builder()
        .build_cartesian_2d(
            Ticked {
                range: xl..xh,
                bold: xb.clone(),
                light: xlight,
            },
            Ticked {
                range: yl..yh,
                bold: yb.clone(),
                light: ylight,
            },
        )
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(axes.x.label.as_str())
        .y_desc(axes.y.label.as_str())
        .label_style(font(TEXT_PX))
        .axis_desc_style(font(LABEL_PX))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.05))
        .draw()
        .map_err(|e| err(&e))?;
    for (i, s) in series.iter().enumerate() {
        let c = s.color.unwrap_or(PALETTE[i % PALETTE.len()]);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter_map(|&(x, y)| Some((place(x, axes.x.scale)?, place(y, axes.y.scale)?)))
            .collect();
        match s.style {
            SeriesStyle::Line => chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map(|_| ()),
            SeriesStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2)))
                .map(|_| ()),
            SeriesStyle::Points(r) => chart
                .draw_series(
                    pts.into_iter()
                        .map(|p| Circle::new(p, r, c.mix(0.6).filled())),
                )
                .map(|_| ()),
            SeriesStyle::Above(r) => chart
                .draw_series(
                    pts.into_iter()
                        .map(|p| TriangleMarker::new((p.0, yh), r, c.filled())),
                )
                .map(|_| ()),
            SeriesStyle::Band => chart
                .draw_series(std::iter::once(Polygon::new(pts, c.mix(0.22).filled())))
                .map(|_| ()),
            SeriesStyle::Marker => chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 7, c.filled())))
                .map(|_| ()),
            SeriesStyle::VLine => chart
                .draw_series(pts.into_iter().flat_map(|p| {
                    DashedLineSeries::new(vec![(p.0, yl), (p.0, yh)], 8, 5, c.stroke_width(2))
                }))
                .map(|_| ()),
        }
        .map_err(|e| err(&e))?;
    }
    Ok(())
}

/// Panels on a `(rows, cols)` grid of [`PANEL_W`] x [`PANEL_H`] cells, as one SVG document.
pub fn grid_svg(
    name: &str,
    grid: (usize, usize),
    panels: &[(Axes, Vec<Series>)],
) -> Result<String, PlotError> {
    let size = (PANEL_W * grid.1 as u32, PANEL_H * grid.0 as u32);
    let err = |e: &dyn std::fmt::Display| PlotError::Draw {
        title: name.to_string(),
        message: e.to_string(),
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let areas = root.split_evenly(grid);
        for (area, (axes, series)) in areas.iter().zip(panels) {
            draw_panel(area, axes, series)?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}

/// One plot with linear axes as a standalone SVG document of `size` pixels.
pub fn plot_xy(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    size: (u32, u32),
) -> Result<String, PlotError> {
    let axes = Axes::new(title, Axis::linear(x_label), Axis::linear(y_label));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| PlotError::Draw {
            title: title.to_string(),
            message: e.to_string(),
        })?;
        draw_panel(&root, &axes, series)?;
        root.present().map_err(|e| PlotError::Draw {
            title: title.to_string(),
            message: e.to_string(),
        })?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_sizes_print_at_8_to_9_pt_in_one_column() {
        for px in [TEXT_PX, LABEL_PX, TITLE_PX] {
            let pt = printed_pt(px, PANEL_W);
            assert!((8.0..=9.5).contains(&pt), "{px} px prints at {pt} pt");
        }
    }

    #[test]
    fn integer_ticks_are_whole_and_print_without_decimals() {
        let (t, step) = linear_ticks(0.3, 7.6, 8, true);
        assert_eq!(t, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(tick_label(t[1], Scale::Linear, step), "2");
        let (t, step) = linear_ticks(0.0, 1000.0, 5, false);
        assert_eq!(t, [0.0, 200.0, 400.0, 600.0, 800.0, 1000.0]);
        assert_eq!(tick_label(t[1], Scale::Linear, step), "200");
        assert_eq!(tick_label(-0.0, Scale::Linear, 0.5), "0.0");
        assert_eq!(tick_label(-0.5, Scale::Linear, 0.5), "-0.5");
        // A narrow integer range still gets whole steps.
        let (t, _) = linear_ticks(1.0, 3.0, 8, true);
        assert_eq!(t, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn log_ticks_sit_at_decades_and_print_values() {
        let (bold, light) = log_ticks(3.0f64.log10(), 6.2);
        let labels: Vec<String> = bold
            .iter()
            .map(|v| tick_label(*v, Scale::Log10, 1.0))
            .collect();
        assert_eq!(labels, ["10", "100", "1000", "10000", "100000", "1e6"]);
        assert!(light.iter().any(|v| (v - 2e3f64.log10()).abs() < 1e-12));
        let (bold, _) = log_ticks(-3.5, -2.2);
        let labels: Vec<String> = bold
            .iter()
            .map(|v| tick_label(*v, Scale::Log10, 1.0))
            .collect();
        assert_eq!(labels, ["0.0005", "0.001", "0.002", "0.005"]);
    }

    #[test]
    fn equal_aspect_gives_both_axes_the_same_scale() {
        // A circle drawn with equal scale: the SVG's polyline spans as many
        // pixels across as up and down.
        let circle: Vec<(f64, f64)> = (0..=64)
            .map(|i| {
                let t = f64::from(i) / 64.0 * std::f64::consts::TAU;
                (30.0 * t.cos(), 100.0 + 30.0 * t.sin())
            })
            .collect();
        let axes = Axes::new("c", Axis::linear("y / mm"), Axis::linear("z / mm")).equal();
        let svg = grid_svg(
            "c",
            (1, 1),
            &[(axes, vec![Series::new("", circle, SeriesStyle::Line)])],
        )
        .unwrap();
        // The polyline with the most points is the circle (the axes are lines of two).
        let pts: Vec<(f64, f64)> = svg
            .split("points=\"")
            .skip(1)
            .map(|l| {
                l.split('"')
                    .next()
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (a, b) = p.split_once(',').unwrap();
                        (a.parse().unwrap(), b.parse().unwrap())
                    })
                    .collect::<Vec<(f64, f64)>>()
            })
            .max_by_key(|p| p.len())
            .expect("the circle");
        let span = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = pts.iter().map(f).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        let (wx, wy) = (span(|p| p.0), span(|p| p.1));
        assert!((wx - wy).abs() <= 2.0, "{wx} px wide, {wy} px high");
    }

    #[test]
    fn the_legend_is_outside_the_plotting_area() {
        let pts: Vec<(f64, f64)> = (0..50).map(|i| (f64::from(i), f64::from(i % 7))).collect();
        let axes = Axes::new("t", Axis::linear("x"), Axis::linear("y"));
        let svg = grid_svg(
            "t",
            (1, 1),
            &[(
                axes,
                vec![
                    Series::new("first series", pts.clone(), SeriesStyle::Points(2)),
                    Series::new("second", pts, SeriesStyle::Line),
                ],
            )],
        )
        .unwrap();
        // The legend's labels are above every data dot.
        let text_y = |label: &str| -> f64 {
            let at = svg.find(label).expect("the label");
            let open = svg[..at].rfind("<text").expect("its text element");
            svg[open..at]
                .split(" y=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap()
                .parse()
                .unwrap()
        };
        let top_dot = svg
            .lines()
            .filter(|l| l.contains("<circle") && l.contains("r=\"2\""))
            .map(|l| -> f64 {
                l.split("cy=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap()
            })
            .fold(f64::MAX, f64::min);
        assert!(text_y("first series") + TEXT_PX / 2.0 < top_dot - 4.0);
        assert!(svg.contains(&format!("font-size=\"{TEXT_PX}\"")), "{svg}");
    }
}
