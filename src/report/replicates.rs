//! The replicated hysteresis study's outputs: the mean table and the
//! targets over the seeds in Markdown, and every seed's own study in a
//! folder of its own.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::hysteresis::{
    StudyWriteError, effects_note, mm_cells, study_files, table_header, write_files,
};
use crate::experiment::hysteresis::replicates::ReplicatedStudy;

fn seeds_label(seeds: &[u64]) -> String {
    match seeds {
        [one] => one.to_string(),
        [first, .., last] => format!("{first} to {last}"),
        [] => String::new(),
    }
}

/// The mean true-tip table over the seeds and the targets, each judged on
/// the ratio of the means, with every seed's own ratio beside it.
pub fn replicates_markdown(r: &ReplicatedStudy) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "True-tip tracking RMSE, mm, the mean over {} seeds ({}; each seed collects, chooses, fits and tracks anew, its history weights too{}):\n",
        r.seeds.len(),
        seeds_label(&r.seeds),
        effects_note(&r.effects_off)
    );
    table_header(
        &mut m,
        &["learner", "data", "history", "loop"],
        &r.trajectories,
    );
    let _ = write!(m, "| (the tracker's systematic error) | | | |");
    mm_cells(&mut m, &r.tracker_offset_mm);
    for closed in [false, true] {
        for row in r.rows.iter().filter(|row| row.closed_loop == closed) {
            let _ = write!(
                m,
                "| {} | {} | {} | {} |",
                row.learner,
                row.data,
                row.history,
                if closed { "closed" } else { "open" }
            );
            mm_cells(&mut m, &row.rmse_true_mm);
        }
    }
    let _ = writeln!(
        m,
        "\nTargets (issue 18), open loop, on the ratio of the mean RMSEs over the seeds (the rows ending \"tracker's frame\" take the reading's RMSE, informative); each seed's own ratio in seed order:\n"
    );
    let _ = writeln!(
        m,
        "| target | ratio of the means | limit | | per seed | seeds meeting it |\n|---|---|---|---|---|---|"
    );
    for t in &r.targets {
        let per_seed: Vec<String> = t.per_seed.iter().map(|x| format!("{x:.3}")).collect();
        let _ = writeln!(
            m,
            "| {} | {:.3} | {} | {} | {} | {} of {} |",
            t.what,
            t.ratio,
            t.limit,
            if t.met { "met" } else { "not met" },
            per_seed.join(", "),
            t.met_in,
            t.per_seed.len()
        );
    }
    m
}

/// Writes every seed's study into `dir/seed-<seed>/` ([`write_study`]) and
/// `replicates.md` and `replicates.json` into `dir` (created if missing),
/// each file whole or not at all; returns the files written.
pub fn write_replicates(dir: &Path, r: &ReplicatedStudy) -> Result<Vec<PathBuf>, StudyWriteError> {
    let mut files = Vec::new();
    for s in &r.studies {
        files.extend(study_files(&dir.join(format!("seed-{}", s.seed)), s)?);
    }
    files.push((
        dir.join("replicates.md"),
        replicates_markdown(r).into_bytes(),
    ));
    files.push((
        dir.join("replicates.json"),
        crate::dataset::json::to_vec_pretty(r)?,
    ));
    write_files(&files)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}
