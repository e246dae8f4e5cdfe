//! Writes a reproduction to its folder: figures first, then the HTML page, then
//! Table 1, all into a staging folder beside the target that is swapped in
//! whole ([`replace_dir_with`]), so a results folder is always one run's, old
//! or new: a failed or interrupted run leaves the old folder as it was.

use std::path::{Path, PathBuf};

use super::figure3::{Figure3Error, figure3_svg};
use super::figures::{figure4_svg, test_errors_svg, tracking_svg};
use super::html::{CONFIG_FILE, Figure, HYSTERESIS_FILE, ROBOT_FILE, report_html};
use super::hysteresis::{loops_svg, reversal_svg, study_markdown};
use super::selection::selection_svg;
use super::svg::PlotError;
use super::table::table1_markdown;
use crate::experiment::reproduce::Reproduction;
use crate::fsutil::{Staging, WriteError, ensure_writable_dir, replace_dir_with, resolve_symlinks};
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
    #[error("writing {what} as TOML")]
    Toml {
        what: &'static str,
        #[source]
        source: crate::dataset::toml_text::TomlTextError,
    },
}

/// The file every reproduction writes; a folder holding it is one a run may replace.
const MARKER: &str = "table1.json";

/// An input file that lies inside the folder a run replaces.
#[derive(Debug, thiserror::Error)]
#[error(
    "{what} {} lies inside the results folder {}: a run replaces the whole folder and would delete it; move the file or choose another folder",
    input.display(),
    out.display()
)]
pub struct InputInsideOutput {
    /// How the caller names the input (`--state`, `state`).
    pub what: String,
    pub input: PathBuf,
    pub out: PathBuf,
}

/// Refuses `input` when it lies inside `out`, the folder a reproduction
/// replaces whole. A folder that does not exist yet holds nothing, and a
/// missing input fails with its own error when it is read.
pub fn refuse_input_inside(out: &Path, what: &str, input: &Path) -> Result<(), InputInsideOutput> {
    let (Ok(dir), Ok(file)) = (std::fs::canonicalize(out), std::fs::canonicalize(input)) else {
        return Ok(());
    };
    if file.starts_with(&dir) {
        return Err(InputInsideOutput {
            what: what.to_string(),
            input: input.to_path_buf(),
            out: out.to_path_buf(),
        });
    }
    Ok(())
}

/// Checks, before any long work, that `dir` can be replaced by a run's folder:
/// its parent folder exists (it is created) and accepts new entries, and `dir`
/// is absent, empty or a previous reproduction's folder. A folder holding other
/// files is refused, since the swap would delete them.
pub fn prepare_output_dir(dir: &Path) -> Result<(), WriteError> {
    let err = |source| WriteError {
        path: dir.to_path_buf(),
        source,
    };
    let target = resolve_symlinks(dir).map_err(err)?;
    match std::fs::symlink_metadata(&target) {
        Ok(m) if m.is_dir() => {
            let mut entries = std::fs::read_dir(&target).map_err(err)?;
            if entries.next().is_some() && !target.join(MARKER).is_file() {
                return Err(err(std::io::Error::new(
                    std::io::ErrorKind::AlreadyExists,
                    format!(
                        "the folder holds files that no reproduction wrote (it has no {MARKER}); a run replaces the whole folder, so give a new or empty one"
                    ),
                )));
            }
        }
        Ok(_) => {
            return Err(err(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "exists and is not a folder",
            )));
        }
        Err(_) => {}
    }
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    ensure_writable_dir(&parent).map_err(|e| err(e.source))
}

/// Writes every output of `r` under `dir`; returns the paths written, in order.
pub fn write_reproduction(
    dir: &Path,
    r: &Reproduction,
    robot: &RobotModel,
) -> Result<Vec<PathBuf>, ReportError> {
    prepare_output_dir(dir)?;
    replace_dir_with(dir, |staging| write_into(staging, r, robot))
}

/// The robot's parameters as the results folder's `robot.toml` holds them.
pub fn robot_toml(params: &crate::robot::RobotParams) -> Result<String, ReportError> {
    crate::dataset::toml_text::to_string(params).map_err(|source| ReportError::Toml {
        what: "the robot parameters",
        source,
    })
}

/// Renders and writes every file of `r` into `staging`.
fn write_into(
    staging: &Staging,
    r: &Reproduction,
    robot: &RobotModel,
) -> Result<Vec<PathBuf>, ReportError> {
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
    for (m, (fig_err, fig_sel)) in r.learned.iter().zip([(6, 7), (10, 11), (14, 12)]) {
        let lower = m.name.to_lowercase();
        figures.push((
            format!("fig{fig_err:02}_{lower}_test_errors.svg"),
            format!(
                "Figure {fig_err}: absolute test-set errors of {} — left, every test sample (outliers past the axis drawn at its edge and counted); right, their distribution on a log axis with the median and the 95th percentile (a log axis cannot show an error of exactly zero; the legend counts them where there are any).",
                m.name
            ),
            test_errors_svg(m.name, &m.test_abs_errors, &out_cols)?,
        ));
        if let Some(s) = r.sweeps.iter().find(|s| s.kind == m.model_kind()) {
            figures.push((
                format!("fig{fig_sel:02}_{lower}_selection.svg"),
                format!(
                    "Figure {fig_sel}: selection of {}'s {} ({}): validation accuracy{}, chosen {} = {}.",
                    m.name,
                    s.parameter,
                    s.criterion,
                    if s.points.iter().any(|p| p.validation_accuracy_std_pct.iter().any(|v| *v > 0.0)) {
                        " with ±1 standard deviation over seeds"
                    } else {
                        ""
                    },
                    s.parameter,
                    s.best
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
        "Figure 15: the 60 mm circle tracked open loop (feedforward IK, equation 15) by each method, in the y-z plane with equal scale.".into(),
        tracking_svg("Open-loop tracking", &open)?,
    ));
    figures.push((
        "fig16_tracking_closed_loop.svg".into(),
        "Figure 16 (beyond the paper): the same circle tracked closed loop (learned IK + PI correction on the measured tip).".into(),
        tracking_svg("Closed-loop tracking", &closed)?,
    ));
    if let Some(h) = &r.hysteresis {
        figures.push((
            "fig17_hysteresis_loops.svg".into(),
            "Figure 17 (beyond the paper): the robot's hysteresis loop, the true tip's y against the right servo's command over a slow reversal, with every effect and with each hysteresis-making effect alone.".into(),
            loops_svg(h)?,
        ));
        for (i, t) in h.trajectories.iter().filter(|t| t.reversal).enumerate() {
            figures.push((
                format!("fig{:02}_reversal_{}.svg", 18 + i, t.label),
                format!(
                    "Figure {} (beyond the paper): the {} tracked by the best static and the best history-aware model of the hysteresis study (true tip, y-z plane), open loop and with the PI correction.",
                    18 + i,
                    t.label.replace('-', " ")
                ),
                reversal_svg(h, &t.label)?,
            ));
        }
    }
    let mut written = Vec::new();
    for (file, _, svg) in &figures {
        written.push(staging.write(Path::new("figures").join(file), svg.as_bytes())?);
    }
    let robot_toml = robot_toml(robot.params())?;
    written.push(staging.write(ROBOT_FILE, robot_toml.as_bytes())?);
    let config = serde_json::to_value(&r.config).map_err(|e| ReportError::Serialize {
        what: "the experiment's configuration",
        message: e.to_string(),
    })?;
    let config_json =
        crate::dataset::json::to_vec_pretty(&config).map_err(|e| ReportError::Serialize {
            what: "the experiment's configuration",
            message: e.to_string(),
        })?;
    written.push(staging.write(CONFIG_FILE, &config_json)?);
    let inline: Vec<Figure> = figures
        .into_iter()
        .map(|(file, caption, svg)| Figure {
            file: format!("figures/{file}"),
            caption,
            svg,
        })
        .collect();
    let html = report_html(r, robot.params(), &inline);
    written.push(staging.write("report.html", html.as_bytes())?);
    let table = serde_json::to_value(&r.table).map_err(|e| ReportError::Serialize {
        what: "Table 1",
        message: e.to_string(),
    })?;
    let json = crate::dataset::json::to_vec_pretty(&table).map_err(|e| ReportError::Serialize {
        what: "Table 1",
        message: e.to_string(),
    })?;
    written.push(staging.write(MARKER, &json)?);
    written.push(staging.write("table1.md", table1_markdown(&r.table).as_bytes())?);
    if let Some(h) = &r.hysteresis {
        written.push(staging.write(HYSTERESIS_FILE, study_markdown(h).as_bytes())?);
        let json = crate::dataset::json::to_vec_pretty(h).map_err(|e| ReportError::Serialize {
            what: "the hysteresis study",
            message: e.to_string(),
        })?;
        written.push(staging.write("hysteresis.json", &json)?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_new_empty_or_previous_results_folder_may_be_replaced() {
        let dir = tempfile::tempdir().unwrap();
        assert!(prepare_output_dir(&dir.path().join("new/results")).is_ok());
        assert!(dir.path().join("new").is_dir(), "the parent is made");
        let empty = dir.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        assert!(prepare_output_dir(&empty).is_ok());
        let previous = dir.path().join("previous");
        std::fs::create_dir(&previous).unwrap();
        std::fs::write(previous.join(MARKER), b"{}").unwrap();
        std::fs::write(previous.join("table1.md"), b"").unwrap();
        assert!(prepare_output_dir(&previous).is_ok());
        let foreign = dir.path().join("home");
        std::fs::create_dir(&foreign).unwrap();
        std::fs::write(foreign.join("thesis.tex"), b"mine").unwrap();
        let e = prepare_output_dir(&foreign).unwrap_err();
        assert!(e.to_string().contains("home"), "{e}");
        assert!(e.source.to_string().contains(MARKER), "{e:?}");
        assert_eq!(std::fs::read(foreign.join("thesis.tex")).unwrap(), b"mine");
    }
}
