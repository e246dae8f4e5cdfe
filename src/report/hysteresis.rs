//! The hysteresis study's outputs: its table and targets in Markdown, the
//! robot's hysteresis loop per effect, and tracking on the reversal
//! trajectories, static against history-aware (SVG).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::svg::{Axes, Axis, PlotError, Series, SeriesStyle, grid_svg};
use crate::experiment::hysteresis::select::Choice;
use crate::experiment::hysteresis::{HysteresisStudy, StudyRow, StudyTrajectory};
use crate::fsutil::{WriteError, write_together};

/// Why the study's files could not be written.
#[derive(Debug, thiserror::Error)]
pub enum StudyWriteError {
    #[error("cannot create the folder {dir}")]
    Dir {
        dir: String,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error("cannot serialise the study")]
    Json(#[from] serde_json::Error),
}

fn model_label(r: &StudyRow) -> String {
    format!(
        "{} {}, {} data",
        r.learner,
        if r.history == "none" {
            "static".to_string()
        } else {
            format!("history {}", r.history)
        },
        r.data
    )
}

/// A legend's name for a row: the learner, `static` or the history as the
/// study asked for it (its chosen weight is in the table), and the paper's
/// data when it is that.
fn short_label(r: &StudyRow) -> String {
    format!(
        "{} {}{}",
        r.learner,
        if r.history == "none" {
            "static"
        } else {
            &r.spec
        },
        if r.data == "paper" {
            " (paper data)"
        } else {
            ""
        }
    )
}

/// A Markdown table's header: the `columns`, then one per trajectory.
pub(crate) fn table_header(m: &mut String, columns: &[&str], trajectories: &[StudyTrajectory]) {
    let _ = write!(m, "|");
    for c in columns {
        let _ = write!(m, " {c} |");
    }
    for t in trajectories {
        let _ = write!(m, " {} |", t.label);
    }
    let _ = write!(m, "\n|");
    for _ in 0..columns.len() + trajectories.len() {
        let _ = write!(m, "---|");
    }
    m.push('\n');
}

/// A row's figures in mm, two decimals, ending the row.
pub(crate) fn mm_cells(m: &mut String, values: &[f64]) {
    for v in values {
        let _ = write!(m, " {v:.2} |");
    }
    m.push('\n');
}

/// The study's table (true-tip RMSE, mm, per trajectory) and the targets,
/// each met or not with the measured ratio.
/// `"; the robot without gravity, lag"` for the effects switched off, or
/// nothing for the robot with every effect: the study's tables say which
/// robot they measured.
pub(crate) fn effects_note(effects_off: &[&str]) -> String {
    if effects_off.is_empty() {
        String::new()
    } else {
        format!("; the robot without {}", effects_off.join(", "))
    }
}

pub fn study_markdown(s: &HysteresisStudy) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "True-tip tracking RMSE, mm (seed {}{}; {} paper rows, {} both-ways rows: bidirectional, babble{}{}).\n",
        s.seed,
        if s.quick { ", quick run" } else { "" },
        s.paper_rows,
        s.both_ways_rows,
        if s.paper_in_both_ways {
            " and the paper's"
        } else {
            ""
        },
        effects_note(&s.effects_off)
    );
    table_header(
        &mut m,
        &["learner", "hyperparameters", "data", "history", "loop"],
        &s.trajectories,
    );
    for closed in [false, true] {
        for r in s.rows.iter().filter(|r| r.closed_loop == closed) {
            let _ = write!(
                m,
                "| {} | {} | {} | {} | {} |",
                r.learner,
                r.hyperparameters,
                r.data,
                r.history,
                if closed { "closed" } else { "open" }
            );
            mm_cells(&mut m, &r.rmse_true_mm);
        }
    }
    let _ = write!(
        m,
        "\nThe same runs open loop, RMSE of the tracker's noise-free reading (the true tip plus the session's bias and the field's distortion: the frame the learners are trained in, without the jitter), mm; the first row is that systematic error itself along each reference, the true-tip RMSE of a model exact in the tracker's frame:\n\n"
    );
    table_header(&mut m, &["learner", "data", "history"], &s.trajectories);
    let _ = write!(m, "| (the tracker's systematic error) | | |");
    mm_cells(&mut m, &s.tracker_offset_mm);
    for r in s.rows.iter().filter(|r| !r.closed_loop) {
        let _ = write!(m, "| {} | {} | {} |", r.learner, r.data, r.history);
        mm_cells(&mut m, &r.rmse_reading_mm);
    }
    let _ = writeln!(
        m,
        "\nTargets (issue 18), open loop (the rows ending \"tracker's frame\" take the reading's RMSE, informative):\n"
    );
    let _ = writeln!(
        m,
        "| target | measured ratio | limit | |\n|---|---|---|---|"
    );
    for t in &s.targets {
        let _ = writeln!(
            m,
            "| {} | {:.3} | {} | {} |",
            t.what,
            t.ratio,
            t.limit,
            if t.met { "met" } else { "not met" }
        );
    }
    let _ = writeln!(
        m,
        "\nEach model's choice on held-out rows (command RMSE, deg; grown: times the grid doubled past its top; weights: the history weights tried, in order, the chosen one in bold, past the grid's ends at the chosen value):\n"
    );
    let _ = writeln!(
        m,
        "| learner | data | history | chosen | tried | grown | at the top | weights | held-out RMSE, deg |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in s.rows.iter().filter(|r| !r.closed_loop) {
        let v = &r.validation;
        // The weight's line search re-tries the chosen value: list each once.
        let mut values: Vec<usize> = Vec::new();
        for c in &v.tried {
            if !values.contains(&c.value) {
                values.push(c.value);
            }
        }
        let tried: Vec<String> = values.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.3} |",
            r.learner,
            r.data,
            r.history,
            r.hyperparameters,
            tried.join(", "),
            v.grown,
            match (v.at_edge, v.limited_by) {
                (true, Some(why)) => format!("yes, the limit: {why}"),
                (true, None) => "yes".to_string(),
                _ => "no".to_string(),
            },
            weights_cell(v),
            v.rmse_deg
        );
    }
    let _ = writeln!(
        m,
        "\nThe robot's hysteresis loop (tip y against the right servo over a reversal), widest gap between the branches, mm:\n"
    );
    let _ = writeln!(m, "| effect | loop width, mm |\n|---|---|");
    for l in &s.loops {
        let _ = writeln!(m, "| {} | {:.2} |", l.effect, l.width_mm);
    }
    m
}

/// The history weights a choice tried, in the order tried, the chosen one
/// in bold, and whether the line search stopped at its limit.
fn weights_cell(v: &Choice) -> String {
    let mut weights: Vec<f64> = Vec::new();
    for c in &v.tried {
        if !weights.contains(&c.weight) {
            weights.push(c.weight);
        }
    }
    if weights.len() < 2 {
        return "-".into();
    }
    let chosen = v.history.weight;
    let cells: Vec<String> = weights
        .iter()
        .map(|w| {
            if *w == chosen {
                format!("**{w}**")
            } else {
                w.to_string()
            }
        })
        .collect();
    let edge = if v.weight_at_edge {
        " (at the limit)"
    } else {
        ""
    };
    format!("{}{edge}", cells.join(", "))
}

/// Tip y against the right servo's command over a reversal, one series per effect.
pub fn loops_svg(s: &HysteresisStudy) -> Result<String, PlotError> {
    let series: Vec<Series> = s
        .loops
        .iter()
        .map(|l| {
            let points = l
                .command_deg
                .iter()
                .copied()
                .zip(l.tip_y_mm.iter().copied())
                .collect();
            Series::new(l.effect.clone(), points, SeriesStyle::Line)
        })
        .collect();
    let title = "The robot's hysteresis loop over a reversal, per effect";
    let axes = Axes::new(
        title,
        Axis::linear("right servo command, deg"),
        Axis::linear("true tip y, mm"),
    );
    grid_svg(title, (1, 1), &[(axes, series)])
}

/// The reference of trajectory `label` and the true tip of the best static
/// and the best history-aware model on it (y-z plane), open loop on the
/// left and with the PI correction on the right, each loop's best by its
/// own true-tip RMSE.
pub fn reversal_svg(s: &HysteresisStudy, label: &str) -> Result<String, PlotError> {
    let j = s.trajectories.iter().position(|t| t.label == label);
    let best = |history: bool, closed: bool| -> Option<(String, String, f64)> {
        let j = j?;
        s.rows
            .iter()
            .filter(|r| r.closed_loop == closed && (r.history != "none") == history)
            .min_by(|a, b| a.rmse_true_mm[j].total_cmp(&b.rmse_true_mm[j]))
            .map(|r| (model_label(r), short_label(r), r.rmse_true_mm[j]))
    };
    let mut panels = Vec::new();
    for closed in [false, true] {
        let mut series = Vec::new();
        for (i, (want, short, rmse)) in [best(false, closed), best(true, closed)]
            .into_iter()
            .flatten()
            .enumerate()
        {
            if let Some(run) = s
                .reversal_runs
                .iter()
                .find(|r| r.trajectory == label && r.model == want && r.closed_loop == closed)
            {
                if i == 0 {
                    series.push(Series::new(
                        "reference",
                        run.reference_yz_mm.clone(),
                        SeriesStyle::Line,
                    ));
                }
                series.push(Series::new(
                    format!("{short}: {rmse:.2} mm"),
                    run.true_yz_mm.clone(),
                    SeriesStyle::Line,
                ));
            }
        }
        let title = format!(
            "{label}, {}",
            if closed {
                "closed loop (PI)"
            } else {
                "open loop"
            }
        );
        panels.push((
            Axes::new(&title, Axis::linear("y, mm"), Axis::linear("z, mm")).equal(),
            series,
        ));
    }
    let title = format!("{label}: the best static and the best history-aware model, true tip");
    grid_svg(&title, (1, 2), &panels)
}

/// Writes `hysteresis.md`, `hysteresis.json`, `hysteresis_loops.svg` and
/// `reversal_<trajectory>.svg` into `dir` (created if missing), each whole
/// or not at all; returns the files written.
pub fn write_study(dir: &Path, s: &HysteresisStudy) -> Result<Vec<PathBuf>, StudyWriteError> {
    let files = study_files(dir, s)?;
    write_files(&files)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// The files of [`write_study`] in `dir` and their bytes, not yet written.
pub(crate) fn study_files(
    dir: &Path,
    s: &HysteresisStudy,
) -> Result<Vec<(PathBuf, Vec<u8>)>, StudyWriteError> {
    let mut files = vec![
        (dir.join("hysteresis.md"), study_markdown(s).into_bytes()),
        (
            dir.join("hysteresis.json"),
            crate::dataset::json::to_vec_pretty(s)?,
        ),
        (dir.join("hysteresis_loops.svg"), loops_svg(s)?.into_bytes()),
    ];
    for t in s.trajectories.iter().filter(|t| t.reversal) {
        files.push((
            dir.join(format!("reversal_{}.svg", t.label)),
            reversal_svg(s, &t.label)?.into_bytes(),
        ));
    }
    Ok(files)
}

/// Writes `files` all or none ([`write_together`]), their folders made first.
pub(crate) fn write_files(files: &[(PathBuf, Vec<u8>)]) -> Result<(), StudyWriteError> {
    for (p, _) in files {
        let dir = crate::fsutil::parent_or_dot(p);
        std::fs::create_dir_all(&dir).map_err(|source| StudyWriteError::Dir {
            dir: dir.display().to_string(),
            source,
        })?;
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    Ok(write_together(&refs)?)
}
