//! Writes a reproduction to its folder: figures first, then the HTML page, then
//! Table 1. Every file is written whole or not at all, so an interrupted run
//! leaves no half-written table.

use std::path::{Path, PathBuf};

use super::figure3::{Figure3Error, figure3_svg};
use super::figures::{figure4_svg, test_errors_svg, tracking_svg};
use super::html::report_html;
use super::selection::selection_svg;
use super::svg::PlotError;
use super::table::table1_markdown;
use crate::experiment::reproduce::Reproduction;
use crate::fsutil::{WriteError, ensure_writable_dir, write_atomic};
use crate::robot::RobotModel;

/// Why the results could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Figure3(#[from] Figure3Error),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error("serialising {what}: {message}")]
    Serialize { what: &'static str, message: String },
}

/// Checks that `dir` and `dir/figures` can be written, before any long work.
pub fn prepare_output_dir(dir: &Path) -> Result<(), WriteError> {
    ensure_writable_dir(dir)?;
    ensure_writable_dir(&dir.join("figures"))
}

/// Writes every output of `r` under `dir`; returns the paths written, in order.
pub fn write_reproduction(
    dir: &Path,
    r: &Reproduction,
    robot: &RobotModel,
) -> Result<Vec<PathBuf>, ReportError> {
    prepare_output_dir(dir)?;
    let out_cols: Vec<String> = r.learned[0].model.output_columns().to_vec();
    let mut figures: Vec<(String, String, String)> = Vec::new(); // (file, caption, svg)
    figures.push((
        "fig03_dataset.svg".into(),
        match r.config.filter {
            Some((window, order)) => format!(
                "Figure 3: the collected dataset as the learners see it, the measured tip de-noised by the Savitzky–Golay filter (window {window}, order {order}) — in three projections, and the servo commands."
            ),
            None => "Figure 3: the collected dataset — the measured tip in three projections and the servo commands.".into(),
        },
        figure3_svg(&r.dataset)?,
    ));
    if let Some(gmr) = r.learned.iter().find(|m| m.name == "GMR") {
        figures.push((
            "fig04_gmm_gmr.svg".into(),
            "Figure 4: the GMM over the training tips and the GMR commands along the reference circle with their ±2σ band.".into(),
            figure4_svg(&gmr.model, &r.train_inputs, &r.reference)?,
        ));
    }
    for (m, (fig_err, fig_sel)) in r
        .learned
        .iter()
        .zip([("06", "07"), ("10", "11"), ("14", "12")])
    {
        let lower = m.name.to_lowercase();
        figures.push((
            format!("fig{fig_err}_{lower}_test_errors.svg"),
            format!("Figure {fig_err}: absolute test-set errors of {}.", m.name),
            test_errors_svg(m.name, &m.test_abs_errors, &out_cols)?,
        ));
        if let Some(s) = r.sweeps.iter().find(|s| s.kind == m.model_kind()) {
            figures.push((
                format!("fig{fig_sel}_{lower}_selection.svg"),
                format!(
                    "Figure {fig_sel}: selection of {}'s {} ({}); chosen {}.",
                    m.name, s.parameter, s.criterion, s.best
                ),
                selection_svg(s, &out_cols)?,
            ));
        }
    }
    let open: Vec<(&str, _)> = r.tracking.iter().map(|t| (t.name, &t.open_loop)).collect();
    let closed: Vec<(&str, _)> = r
        .tracking
        .iter()
        .map(|t| (t.name, &t.closed_loop))
        .collect();
    figures.push((
        "fig15_tracking_open_loop.svg".into(),
        "Figure 15: the 60 mm circle tracked open loop (feedforward IK, equation 15) by each method.".into(),
        tracking_svg("Open-loop tracking", &open)?,
    ));
    figures.push((
        "fig15_tracking_closed_loop.svg".into(),
        "Beyond the paper: the same circle tracked closed loop (learned IK + PI correction on the measured tip).".into(),
        tracking_svg("Closed-loop tracking", &closed)?,
    ));
    let mut written = Vec::new();
    for (file, _, svg) in &figures {
        let p = dir.join("figures").join(file);
        write_atomic(&p, svg.as_bytes())?;
        written.push(p);
    }
    let robot_toml = toml::to_string(robot.params()).map_err(|e| ReportError::Serialize {
        what: "robot parameters",
        message: e.to_string(),
    })?;
    let inline: Vec<(String, String)> = figures.into_iter().map(|(_, c, s)| (c, s)).collect();
    let html = report_html(r, &robot_toml, &inline);
    let p = dir.join("report.html");
    write_atomic(&p, html.as_bytes())?;
    written.push(p);
    let json = serde_json::to_vec_pretty(&r.table).map_err(|e| ReportError::Serialize {
        what: "Table 1",
        message: e.to_string(),
    })?;
    let p = dir.join("table1.json");
    write_atomic(&p, &json)?;
    written.push(p);
    let p = dir.join("table1.md");
    write_atomic(&p, table1_markdown(&r.table).as_bytes())?;
    written.push(p);
    Ok(written)
}
