//! `select`: sweep a learner's hyperparameter on a validation split and draw
//! the selection curve.

use std::path::PathBuf;

use serde::Serialize;

use super::{DataConfig, LoadedData, Progress, WorkflowError};
use crate::fsutil::write_atomic;
use crate::learn::lwr::{LwrParams, sweep_lwr};
use crate::learn::select::{ModelKind, Sweep, ValidationSplit, sweep};
use crate::report::selection::selection_svg;

/// What to sweep; built by [`SelectConfig::new`].
#[derive(Debug, Clone)]
pub struct SelectConfig {
    data: DataConfig,
    model: ModelKind,
    values: Vec<usize>,
    repeats: usize,
    seed: u64,
    out: PathBuf,
    lwr: LwrParams,
}

impl SelectConfig {
    /// Sweeps `model`'s default range ([`ModelKind::default_range`]) with 10
    /// seeds per ELM hidden size and seed 1, drawing the curve to
    /// `select_<parameter>.svg`.
    pub fn new(data: DataConfig, model: ModelKind) -> Self {
        Self {
            data,
            model,
            values: model.default_range(),
            repeats: 10,
            seed: 1,
            out: PathBuf::from(format!("select_{}.svg", model.parameter())),
            lwr: LwrParams::default(),
        }
    }

    /// LWR: the kernel, ridge and degree to sweep k with.
    pub fn lwr(mut self, lwr: LwrParams) -> Self {
        self.lwr = lwr;
        self
    }

    /// The values of the hyperparameter to try (at least one).
    pub fn values(mut self, values: Vec<usize>) -> Result<Self, WorkflowError> {
        if values.is_empty() {
            return Err(crate::learn::model::ModelError::EmptySweep.into());
        }
        self.values = values;
        Ok(self)
    }

    /// ELM: seeds per hidden size, for the mean and spread of the accuracy
    /// (at least 1).
    pub fn repeats(mut self, repeats: usize) -> Result<Self, WorkflowError> {
        if repeats == 0 {
            return Err(WorkflowError::NoRepeats);
        }
        if repeats > crate::learn::select::MAX_REPEATS {
            return Err(crate::learn::model::ModelError::TooManyRepeats(repeats).into());
        }
        self.repeats = repeats;
        Ok(self)
    }

    /// Seed of the validation split, the initialisation and the ELM weights.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Where to draw the selection curve (SVG).
    pub fn out(mut self, out: impl Into<PathBuf>) -> Self {
        self.out = out.into();
        self
    }
}

/// A finished sweep and where its curve went; serialised, the object
/// `select --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SelectReport {
    /// The selection curve written.
    pub figure: String,
    pub sweep: Sweep,
}

/// Sweeps `values` of `kind`'s hyperparameter on a validation split (seeded
/// by `split_seed`) of the rows of `xy`, fitting with `seed` (ELM: `repeats`
/// seeds from it); `progress` sees one stage of one unit per fit.
pub fn sweep_rows(
    kind: ModelKind,
    values: &[usize],
    repeats: usize,
    seed: u64,
    xy: &LoadedData,
    split_seed: u64,
    progress: &dyn Progress,
) -> Result<Sweep, WorkflowError> {
    let validation = ValidationSplit::new(&xy.inputs, &xy.outputs, split_seed);
    let repeats = if kind == ModelKind::Elm { repeats } else { 1 };
    progress.begin("sweeping", (values.len() * repeats) as u64);
    Ok(sweep(
        kind,
        values,
        repeats,
        seed,
        &validation.data(&xy.input_columns, &xy.output_columns),
        &|| progress.advance(),
    )?)
}

/// [`sweep_rows`] for LWR with the kernel, ridge and degree of `template`.
pub fn sweep_rows_lwr(
    template: LwrParams,
    values: &[usize],
    xy: &LoadedData,
    split_seed: u64,
    progress: &dyn Progress,
) -> Result<Sweep, WorkflowError> {
    let validation = ValidationSplit::new(&xy.inputs, &xy.outputs, split_seed);
    progress.begin("sweeping", values.len() as u64);
    Ok(sweep_lwr(
        template,
        values,
        &validation.data(&xy.input_columns, &xy.output_columns),
        &|| progress.advance(),
    )?)
}

/// Runs `select`: reads the data, sweeps, draws the curve.
pub fn select(
    config: &SelectConfig,
    progress: &dyn Progress,
) -> Result<SelectReport, WorkflowError> {
    let xy = config.data.load()?;
    let s = if config.model == ModelKind::Lwr {
        sweep_rows_lwr(config.lwr, &config.values, &xy, config.seed, progress)?
    } else {
        sweep_rows(
            config.model,
            &config.values,
            config.repeats,
            config.seed,
            &xy,
            config.seed,
            progress,
        )?
    };
    let svg = selection_svg(&s, &xy.output_columns)?;
    write_atomic(&config.out, svg.as_bytes())?;
    Ok(SelectReport {
        figure: config.out.display().to_string(),
        sweep: s,
    })
}
