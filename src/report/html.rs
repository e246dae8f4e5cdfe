//! `results/report.html`: one self-contained page with Table 1 beside the
//! paper's numbers, the figures inline, the parameters used and how to rerun.

use std::fmt::Write as _;

use super::table::{opt, with_spread};
use crate::dataset::io::format_number;
use crate::experiment::hysteresis::HysteresisStudy;
use crate::experiment::reproduce::Reproduction;
use crate::experiment::{PAPER_TABLE1, Table1};
use crate::robot::RobotParams;

/// The robot's parameters beside the report, loadable with `--robot`.
pub const ROBOT_FILE: &str = "robot.toml";
/// The experiment's configuration beside the report (JSON).
pub const CONFIG_FILE: &str = "experiment.json";
/// The hysteresis section's tables beside the report (Markdown; its JSON
/// beside it as `hysteresis.json`).
pub const HYSTERESIS_FILE: &str = "hysteresis.md";

/// One figure of the page: its file (relative to the page), caption and SVG document.
pub struct Figure {
    pub file: String,
    pub caption: String,
    pub svg: String,
}

/// `value` flattened to `(dotted.key, text)` rows: numbers as the files write
/// them, short lists on one line, long ones by their length.
fn flatten(prefix: &str, value: &serde_json::Value, out: &mut Vec<(String, String)>) {
    use serde_json::Value;
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    let scalar = |v: &Value| match v {
        Value::Number(n) if n.is_f64() => n.as_f64().map_or_else(|| n.to_string(), format_number),
        Value::Number(n) => n.to_string(),
        Value::String(s) => s.clone(),
        Value::Null => "none".into(),
        other => other.to_string(),
    };
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                flatten(&key(k), v, out);
            }
        }
        Value::Array(items) if items.iter().all(|v| !v.is_object() && !v.is_array()) => {
            let text = if items.len() <= 6 {
                items.iter().map(scalar).collect::<Vec<_>>().join(", ")
            } else {
                format!("{} values (see the raw file)", items.len())
            };
            out.push((prefix.to_string(), text));
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), v, out);
            }
        }
        v => out.push((prefix.to_string(), scalar(v))),
    }
}

/// A compact table of `rows`, three name-value pairs per line.
fn parameter_table(rows: &[(String, String)]) -> String {
    let mut s = String::from("<table class=params><tbody>");
    for chunk in rows.chunks(3) {
        s.push_str("<tr>");
        for (k, v) in chunk {
            let _ = write!(s, "<th>{}</th><td>{}</td>", escape(k), escape(v));
        }
        s.push_str("</tr>");
    }
    s.push_str("</tbody></table>");
    s
}

/// The parameters of `value` as [`parameter_table`].
fn parameters_html(value: &impl serde::Serialize) -> String {
    let mut rows = Vec::new();
    if let Ok(v) = serde_json::to_value(value) {
        flatten("", &v, &mut rows);
    }
    parameter_table(&rows)
}

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn table_html(t: &Table1) -> String {
    let mut s = String::from(
        "<table><thead><tr><th rowspan=2>Method</th><th rowspan=2>Hyperparameters</th>\
         <th colspan=2>Accuracy left %</th><th colspan=2>Accuracy right %</th>\
         <th colspan=2>Training time / s</th><th colspan=3>Open-loop RMSE / mm</th>\
         <th colspan=2>Closed-loop RMSE / mm</th></tr><tr>\
         <th>ours</th><th class=paper>paper</th><th>ours</th><th class=paper>paper</th>\
         <th>ours</th><th class=paper>paper</th><th>tracker</th><th>true tip</th><th class=paper>paper</th>\
         <th>tracker</th><th>true tip</th></tr></thead><tbody>",
    );
    for m in &t.methods {
        let p = PAPER_TABLE1.iter().find(|p| p.name == m.name);
        let hyper = &m.hyperparameters_summary;
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td class=paper>{}</td><td>{}</td><td class=paper>{}</td>\
             <td>{}</td><td class=paper>{}</td><td>{:.3}</td><td>{:.3}</td><td class=paper>{}</td><td>{:.3}</td><td>{:.3}</td></tr>",
            escape(&m.name),
            escape(hyper),
            with_spread(m.accuracy_left_pct, m.accuracy_left_std_pct),
            opt(p.and_then(|p| p.accuracy_left_pct), 2),
            with_spread(m.accuracy_right_pct, m.accuracy_right_std_pct),
            opt(p.and_then(|p| p.accuracy_right_pct), 2),
            opt(m.train_time_s, 4),
            opt(p.and_then(|p| p.train_time_s), 4),
            m.tracking_rmse_mm,
            m.tracking_rmse_true_mm,
            opt(p.map(|p| p.tracking_rmse_mm), 3),
            m.closed_loop_rmse_mm,
            m.closed_loop_rmse_true_mm,
        );
    }
    s.push_str("</tbody></table>");
    s
}

/// The learned IK that tracks best, as "NAME at X mm".
fn best_learned(rows: &[(&str, f64)]) -> Option<String> {
    rows.iter()
        .filter(|(name, _)| *name != "CC-IK")
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(name, rmse)| format!("{name} at {rmse:.2} mm"))
}

/// CC-IK's tracking RMSE, and the least improvement of a learned IK on it in
/// %, rounded down to 0.1 so that "at least" holds.
fn cc_and_least_improvement(rows: &[(&str, f64)]) -> Option<(f64, f64)> {
    let cc = rows.iter().find(|(name, _)| *name == "CC-IK")?.1;
    let worst = rows
        .iter()
        .filter(|(name, _)| *name != "CC-IK")
        .map(|(_, rmse)| *rmse)
        .reduce(f64::max)?;
    Some((cc, (1000.0 * (1.0 - worst / cc)).floor() / 10.0))
}

/// Observations computed from this run's numbers and the paper's Table 1
/// ([`PAPER_TABLE1`]), for the "how it differs" section.
fn observations(t: &Table1) -> Vec<String> {
    let ours: Vec<(&str, f64)> = t
        .methods
        .iter()
        .map(|m| (m.name.as_str(), m.tracking_rmse_mm))
        .collect();
    let paper: Vec<(&str, f64)> = PAPER_TABLE1
        .iter()
        .map(|p| (p.name, p.tracking_rmse_mm))
        .collect();
    let mut out = Vec::new();
    if let (Some(b), Some(p)) = (best_learned(&ours), best_learned(&paper)) {
        out.push(format!(
            "Best open-loop tracker here: {b} (the paper's best: {p})."
        ));
    }
    if let (Some((cc, least)), Some((paper_cc, paper_least))) = (
        cc_and_least_improvement(&ours),
        cc_and_least_improvement(&paper),
    ) {
        out.push(format!(
            "CC-IK tracks at {cc:.2} mm against {paper_cc:.2} mm on the hardware; every learned IK improves on it by at least {least:.1} % (in the paper by at least {paper_least:.1} %)."
        ));
    }
    out
}

/// The whole page: the figures inlined, each linked to its file; the
/// parameters of the run and the robot as compact tables, linked to the raw
/// files [`CONFIG_FILE`] and [`ROBOT_FILE`] beside it.
pub fn report_html(r: &Reproduction, robot: &RobotParams, figures: &[Figure]) -> String {
    let t = &r.table;
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8>\
         <title>tendon-ik: reproduction of Xu et al. 2016</title><style>\
         body{{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;font-size:0.9em}}td,th{{border:1px solid #bbb;padding:4px 7px;text-align:right}}\
         td:first-child,td:nth-child(2){{text-align:left}}th{{background:#eef}}.paper{{background:#f6f6f6;color:#555}}\
         figure{{margin:1.5em 0}}figure svg{{max-width:100%;height:auto;border:1px solid #ddd}}\
         pre{{background:#f6f6f6;padding:0.8em;overflow:auto;font-size:0.85em}}code{{font-size:0.85em}}\
         table.params th{{background:#f3f3fa;text-align:left;font-weight:normal;color:#444}}table.params td{{text-align:right}}\
         </style></head><body>"
    );
    let _ = write!(
        s,
        "<h1>tendon-ik: learning the inverse kinematics of a tendon-driven serpentine manipulator</h1>\
         <p>A reproduction of Xu, Chen, Lau and Ren, <em>Data-driven methods towards learning the highly \
         nonlinear inverse kinematics of tendon-driven surgical manipulators</em> (2016), on tendon-ik's \
         virtual robot. Seed {}, {} samples ({} training, {} test), tracker noise {:.2} mm RMS, \
         pipeline wall time {:.1} s{}.</p>",
        t.seed,
        t.dataset.samples,
        t.dataset.train,
        t.dataset.test,
        t.sensor_noise_mm,
        t.wall_time_s,
        if t.quick {
            " — <strong>quick mode</strong>: reduced data, sweeps and laps"
        } else {
            ""
        }
    );
    if let Some(note) = crate::report::table::state_note(t) {
        let _ = write!(s, "<p><strong>{}</strong></p>", escape(&note));
    }
    s.push_str("<h2>Table 1</h2><p>Every number in the white columns was produced by this run; the grey columns are copied from the paper's Table 1. Accuracy is <code>100 (1 - RMSE)</code> of the command normalised to [-1, 1] (docs/METRICS.md); the ELM's accuracies are the mean ± standard deviation over repeated seeds (its training time is the one fit that is tracked).</p>");
    s.push_str(&table_html(t));
    if let Some(note) = crate::report::table::pooled_note(t) {
        let _ = write!(s, "<p>{}</p>", escape(&note));
    }
    s.push_str("<h2>Where this run differs from the paper, and why it may</h2><ul>");
    for o in observations(t) {
        let _ = write!(s, "<li>{}</li>", escape(&o));
    }
    s.push_str(
        "<li>The robot is a simulation. Its friction, tendon stretch and slack, backlash, lag and tracker noise \
         were calibrated so that CC-IK misses the circle by about as much as on the hardware (docs/ROBOT.md), \
         but its nonlinearity is smoother and more repeatable than a real robot after hours of use \
         (the paper notes tendon slack appearing over time and low repeatability). Learned models therefore \
         tend to track better here, and the ranking of the three learners can differ.</li>\
         <li>Accuracies depend on the reading of the paper's undefined \"prediction accuracy\" and on the spread \
         of the commands in the dataset; ours are on the de-noised, 90/10-split virtual dataset.</li>\
         <li>Training times are from this machine and this implementation (Rust), not MATLAB on a 2011 laptop.</li>\
         <li>Closed-loop tracking is beyond the paper (its stated future work): the learned IK is the \
         feedforward and a PI correction on the measured tip error shifts its target. It drives the \
         <em>measured</em> tip to the reference, so the tracker's per-session bias remains in the true-tip error.</li></ul>",
    );
    if let Some(h) = &r.hysteresis {
        s.push_str(&hysteresis_section(h));
        if t.robot_state.is_some() {
            s.push_str("<p>This section ran on a new robot of the same parameters: the used robot's state above is the paper pipeline's start only.</p>");
        }
    }
    s.push_str("<h2>Figures</h2>");
    for f in figures {
        let body = f.svg.find("<svg").map_or(f.svg.as_str(), |i| &f.svg[i..]);
        let _ = write!(
            s,
            "<figure>{body}<figcaption>{} <a href=\"{}\">SVG</a></figcaption></figure>",
            escape(&f.caption),
            escape(&f.file)
        );
    }
    let _ = write!(
        s,
        "<h2>Parameters</h2><h3>Experiment (<a href=\"{CONFIG_FILE}\">{CONFIG_FILE}</a>)</h3>{}\
         <h3>Robot (<a href=\"{ROBOT_FILE}\">{ROBOT_FILE}</a>, loadable with <code>--robot</code>)</h3>{}\
         <p>Raw results: <a href=\"table1.json\">table1.json</a>, <a href=\"table1.md\">table1.md</a>; every figure as an SVG file in <a href=\"figures/\">figures/</a>.</p>",
        parameters_html(&r.config),
        parameters_html(robot)
    );
    let _ = write!(
        s,
        "<h2>How to rerun</h2><pre>cargo run --release -- reproduce --seed {}{}\n\
         # single steps\n\
         tendon-ik collect --out data.csv --seed {}\n\
         tendon-ik select --data data.csv --model gmr\n\
         tendon-ik train --data data.csv --model knn --k 2 --out knn.json\n\
         tendon-ik track --model knn.json --closed-loop --json</pre></body></html>",
        t.seed,
        if t.quick { " --quick" } else { "" },
        t.seed
    );
    s
}

/// The section beyond the paper: the hysteresis study's true-tip table and
/// its targets (figures 17 and on are in the figure list).
fn hysteresis_section(h: &HysteresisStudy) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<h2>Beyond the paper: hysteresis</h2><p>The paper's learners map the tip alone to the commands, \
         and its data and test circle turn one way at one speed, so they learn one branch of each \
         hysteresis loop. This section trains {} static on the paper's data and on data that turns both \
         ways at two speeds ({} and {} rows), and with history inputs (the tip's motion over the last \
         control steps) on the both-ways data, each chosen on held-out rows, then tracks the circle both \
         ways at the paper's speed and twice it, a figure eight and lines back and forth (docs/HYSTERESIS.md; \
         <code>tendon-ik hysteresis-study</code> adds GMR). True-tip RMSE, mm; \
         <a href=\"{HYSTERESIS_FILE}\">{HYSTERESIS_FILE}</a> (and <a href=\"hysteresis.json\">hysteresis.json</a>) has the tracker's frame and every choice.</p>",
        {
            let mut names: Vec<&str> = Vec::new();
            for r in &h.rows {
                if !names.contains(&r.learner) {
                    names.push(r.learner);
                }
            }
            names.join(" and ")
        },
        h.paper_rows,
        h.both_ways_rows
    );
    s.push_str("<table><thead><tr><th>learner</th><th>data</th><th>history</th><th>loop</th>");
    for t in &h.trajectories {
        let _ = write!(s, "<th>{}</th>", escape(&t.label));
    }
    s.push_str("</tr></thead><tbody>");
    for closed in [false, true] {
        for r in h.rows.iter().filter(|r| r.closed_loop == closed) {
            let _ = write!(
                s,
                "<tr><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td><td style=\"text-align:left\">{}</td>",
                r.learner,
                r.data,
                escape(&r.history),
                if closed { "closed" } else { "open" }
            );
            for v in &r.rmse_true_mm {
                let _ = write!(s, "<td>{v:.2}</td>");
            }
            s.push_str("</tr>");
        }
    }
    s.push_str("</tbody></table><p>The issue's targets, open loop, true tip (one seed; <code>hysteresis-study --replicates 5</code> judges them on the mean of five):</p><table><thead><tr><th>target</th><th>ratio</th><th>limit</th><th></th></tr></thead><tbody>");
    for t in h
        .targets
        .iter()
        .filter(|t| !t.what.ends_with("tracker's frame"))
    {
        let _ = write!(
            s,
            "<tr><td style=\"text-align:left\">{}</td><td>{:.3}</td><td>{}</td><td>{}</td></tr>",
            escape(&t.what),
            t.ratio,
            t.limit,
            if t.met { "met" } else { "not met" }
        );
    }
    s.push_str("</tbody></table>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn improvements_are_computed_and_rounded_down() {
        let paper: Vec<(&str, f64)> = PAPER_TABLE1
            .iter()
            .map(|p| (p.name, p.tracking_rmse_mm))
            .collect();
        // GMR's 2.5556 mm against CC-IK's 8.3359 mm: 69.34 %.
        assert_eq!(cc_and_least_improvement(&paper), Some((8.3359, 69.3)));
        assert_eq!(best_learned(&paper).as_deref(), Some("KNNR at 2.15 mm"));
        // 75.63 % is "at least 75.6 %", never 75.7 % or 76 %.
        let ours = [("CC-IK", 8.061), ("KNNR", 1.964), ("GMR", 1.5)];
        assert_eq!(cc_and_least_improvement(&ours), Some((8.061, 75.6)));
        assert_eq!(cc_and_least_improvement(&ours[1..]), None);
    }

    #[test]
    fn parameters_flatten_to_one_row_per_leaf() {
        let v = serde_json::json!({"a": {"b": -0.0, "c": [1.0, 2.5]}, "d": "x", "e": null, "f": [0, 1, 2, 3, 4, 5, 6]});
        let mut rows = Vec::new();
        flatten("", &v, &mut rows);
        let rows: Vec<(&str, &str)> = rows.iter().map(|(k, v)| (k.as_str(), v.as_str())).collect();
        assert_eq!(
            rows,
            [
                ("a.b", "0"),
                ("a.c", "1, 2.5"),
                ("d", "x"),
                ("e", "none"),
                ("f", "7 values (see the raw file)")
            ]
        );
        let t = parameter_table(&[("k".into(), "<v>".into())]);
        assert!(t.contains("<th>k</th><td>&lt;v&gt;</td>"), "{t}");
    }

    #[test]
    fn escape_neutralises_markup() {
        assert_eq!(
            escape("<a href=\"x\">&</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&lt;/a&gt;"
        );
    }
}
