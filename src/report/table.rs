//! Table 1 as Markdown (terminal and `results/table1.md`), each measured figure
//! beside the paper's.

use std::fmt::Write as _;

use crate::experiment::{PAPER_TABLE1, PaperRow, Table1};

/// A figure with `digits` decimals, or "n/a" where it does not apply.
pub(crate) fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.digits$}"))
}

/// "mean ± sd" where a spread over seeds exists, else the plain figure.
pub(crate) fn with_spread(v: Option<f64>, sd: Option<f64>) -> String {
    match (v, sd) {
        (Some(v), Some(sd)) => format!("{v:.2} ± {sd:.2}"),
        (v, _) => opt(v, 2),
    }
}

fn paper(name: &str) -> Option<&'static PaperRow> {
    PAPER_TABLE1.iter().find(|p| p.name == name)
}

/// The accuracy pooled over both motors for every method that has one, beside
/// the paper's single ELM figure, which is read as pooled (docs/METRICS.md).
pub(crate) fn pooled_note(t: &Table1) -> Option<String> {
    let figures: Vec<String> = t
        .methods
        .iter()
        .filter_map(|m| {
            let pooled = m.accuracy_pooled_pct?;
            let paper = match paper(&m.name) {
                // The paper's ELM row gives one figure for both motors.
                Some(p)
                    if p.accuracy_left_pct.is_some()
                        && p.accuracy_left_pct == p.accuracy_right_pct =>
                {
                    format!(" (paper {})", opt(p.accuracy_left_pct, 2))
                }
                _ => String::new(),
            };
            Some(format!("{} {pooled:.2} %{paper}", m.name))
        })
        .collect();
    (!figures.is_empty()).then(|| {
        format!(
            "Accuracy pooled over both motors (one RMSE over both normalised commands, the reading of the paper's single ELM figure): {}.",
            figures.join(", ")
        )
    })
}

/// The used robot a run started from (`reproduce --state`), in words; `None`
/// for a new robot.
pub(crate) fn state_note(t: &Table1) -> Option<String> {
    let st = t.robot_state.as_ref()?;
    let creep: Vec<String> = st.creep_mm.iter().map(|c| format!("{c:.3}")).collect();
    Some(format!(
        "Robot: a used robot, resumed from the state file {} (creep per tendon at 0, 90, 180, 270 degrees: {} mm; {:.2} h of use before this run), not the new robot.",
        st.path,
        creep.join(", "),
        st.elapsed_s / 3600.0
    ))
}

/// Renders Table 1: one row per method, "ours / paper" where the paper has a figure.
///
/// ```
/// use tendon_ik::experiment::{DatasetSummary, MethodRow, Table1};
/// use tendon_ik::report::table::table1_markdown;
/// let t = Table1 {
///     seed: 1, quick: true, sensor_noise_mm: 1.4, wall_time_s: 2.0,
///     dataset: DatasetSummary { samples: 100, train: 90, test: 10 },
///     robot_state: None,
///     methods: vec![MethodRow {
///         name: "CC-IK".into(), hyperparameters: serde_json::Value::Null,
///         hyperparameters_summary: "none".into(),
///         accuracy_right_pct: None, accuracy_left_pct: None,
///         accuracy_right_std_pct: None, accuracy_left_std_pct: None,
///         accuracy_pooled_pct: None, repeats: None,
///         train_time_s: None, tracking_rmse_mm: 7.5, tracking_rmse_true_mm: 7.25,
///         closed_loop_rmse_mm: 1.0, closed_loop_rmse_true_mm: 1.125,
///     }],
/// };
/// let md = table1_markdown(&t);
/// assert!(md.contains("| CC-IK |"));
/// assert!(md.contains("7.500") && md.contains("8.336"));
/// ```
pub fn table1_markdown(t: &Table1) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table 1: {} samples ({} train / {} test), seed {}, tracker noise {:.2} mm RMS{}; run took {:.1} s.\n",
        t.dataset.samples,
        t.dataset.train,
        t.dataset.test,
        t.seed,
        t.sensor_noise_mm,
        if t.quick {
            ", QUICK MODE (reduced data and sweeps)"
        } else {
            ""
        },
        t.wall_time_s
    );
    if let Some(note) = state_note(t) {
        let _ = writeln!(s, "{note}\n");
    }
    let _ = writeln!(
        s,
        "| Method | Hyperparameters | Accuracy left % (paper) | Accuracy right % (paper) | Training time s (paper) | Tracking RMSE mm, tracker (paper) | Tracking RMSE mm, true tip | Closed-loop RMSE mm, tracker | Closed-loop RMSE mm, true tip |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for m in &t.methods {
        let p = paper(&m.name);
        let hyper = m.hyperparameters_summary.replace('|', "/");
        let _ = writeln!(
            s,
            "| {} | {} | {} ({}) | {} ({}) | {} ({}) | {:.3} ({}) | {:.3} | {:.3} | {:.3} |",
            m.name,
            hyper,
            with_spread(m.accuracy_left_pct, m.accuracy_left_std_pct),
            opt(p.and_then(|p| p.accuracy_left_pct), 2),
            with_spread(m.accuracy_right_pct, m.accuracy_right_std_pct),
            opt(p.and_then(|p| p.accuracy_right_pct), 2),
            opt(m.train_time_s, 4),
            opt(p.and_then(|p| p.train_time_s), 4),
            m.tracking_rmse_mm,
            opt(p.map(|p| p.tracking_rmse_mm), 3),
            m.tracking_rmse_true_mm,
            m.closed_loop_rmse_mm,
            m.closed_loop_rmse_true_mm,
        );
    }
    if let Some(note) = pooled_note(t) {
        let _ = writeln!(s, "\n{note}");
    }
    s
}
