//! An ensemble of ELMs that differ only in their random hidden layer: the
//! paper's repeated trainings put to use. Member `i` is fitted with seed
//! `seed + i` (the seeds [`super::sweep_hidden`] repeats over), the
//! prediction is the members' mean and its spread over the members is the
//! predictive standard deviation. Member 0 is the plain ELM of the same
//! hyperparameters, and an ensemble of one is that ELM, bit for bit.
//!
//! [`Elm`] holds member 0 as its own layers and the others in `members`;
//! the model file lists the others under `members`, absent for one ELM, so
//! files written before ensembles load unchanged.

use serde::{Deserialize, Serialize};

use super::errors::ElmError;
use super::hyperparams::{ElmParams, ElmValidParams};
use super::layers::Layers;
use super::model::Elm;
use crate::learn::ParamGuard;
use crate::learn::data::check_matrix;
use crate::matrix::RowMatrix;

/// Outputs up to this many keep a query's scratch on the stack; wider ones
/// (only a bare ELM can have them; an `IkModel` has at most 16) allocate it.
const MAX_STACK_OUTPUTS: usize = 16;

impl ElmValidParams {
    /// Members 1 to `ensemble - 1`, member `i` with seed `seed + i`, one
    /// after another (each fit is itself spread over the rayon pool, and
    /// one at a time keeps the memory of a single fit).
    pub(super) fn fit_members(
        &self,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
    ) -> Result<Vec<Layers>, ElmError> {
        (1..self.ensemble())
            .map(|i| {
                ElmParams::from(*self)
                    .seed(self.seed().wrapping_add(i as u64))
                    .ensemble(1)
                    .check()?
                    .fit_layers(inputs, outputs)
            })
            .collect()
    }
}

/// The mean of member 0 (`first`) and `rest` at `x`: member 0's prediction,
/// plus each other member's in order, divided by their number. Allocates
/// nothing for up to [`MAX_STACK_OUTPUTS`] outputs.
pub(super) fn predict_mean_into(first: &Layers, rest: &[Layers], x: &[f64], out: &mut [f64]) {
    first.predict_into(x, out);
    if rest.is_empty() {
        return;
    }
    with_scratch(out.len(), |tmp| {
        for m in rest {
            m.predict_into(x, tmp);
            for (o, t) in out.iter_mut().zip(tmp.iter()) {
                *o += t;
            }
        }
    });
    let n = (rest.len() + 1) as f64;
    out.iter_mut().for_each(|o| *o /= n);
}

/// [`predict_mean_into`] for every row of `inputs` (`n x d_in`) into `out`
/// (`n x d_out`), each member's batch in turn: the same sums in the same
/// order, so the same bits as row by row.
pub(super) fn predict_mean_batch(
    first: &Layers,
    rest: &[Layers],
    inputs: &RowMatrix,
    out: &mut RowMatrix,
) {
    first.predict_batch(inputs, out);
    if rest.is_empty() {
        return;
    }
    let mut tmp = RowMatrix::zeros(out.n_rows(), out.n_cols());
    for m in rest {
        m.predict_batch(inputs, &mut tmp);
        for (o, t) in out.as_mut_slice().iter_mut().zip(tmp.as_slice()) {
            *o += t;
        }
    }
    let n = (rest.len() + 1) as f64;
    out.as_mut_slice().iter_mut().for_each(|o| *o /= n);
}

/// The members' variance at `x` about their mean (dividing by the number of
/// members: the variance of the equal mixture of their predictions), by
/// Welford's update, so members that coincide give exactly 0. Writes
/// `variance` and returns true for two or more members; false for one.
/// Allocates nothing for up to [`MAX_STACK_OUTPUTS`] outputs.
pub(super) fn variance_into(
    first: &Layers,
    rest: &[Layers],
    x: &[f64],
    variance: &mut [f64],
) -> bool {
    if rest.is_empty() {
        return false;
    }
    let d_out = variance.len();
    with_scratch(3 * d_out, |buf| {
        let (pred, buf) = buf.split_at_mut(d_out);
        let (mean, m2) = buf.split_at_mut(d_out);
        mean.fill(0.0);
        m2.fill(0.0);
        for (i, m) in std::iter::once(first).chain(rest).enumerate() {
            m.predict_into(x, pred);
            let count = (i + 1) as f64;
            for ((p, mu), s) in pred.iter().zip(mean.iter_mut()).zip(m2.iter_mut()) {
                let delta = p - *mu;
                *mu += delta / count;
                *s += delta * (p - *mu);
            }
        }
        let n = (rest.len() + 1) as f64;
        for (v, s) in variance.iter_mut().zip(m2.iter()) {
            *v = s / n;
        }
    });
    true
}

/// Runs `f` on `len` zeros: on the stack up to `3 x MAX_STACK_OUTPUTS`.
fn with_scratch(len: usize, f: impl FnOnce(&mut [f64])) {
    if len <= 3 * MAX_STACK_OUTPUTS {
        let mut buf = [0.0; 3 * MAX_STACK_OUTPUTS];
        f(&mut buf[..len]);
    } else {
        f(&mut vec![0.0; len]);
    }
}

/// One member beyond the first, as the model file stores it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(super) struct MemberData {
    input_weights: RowMatrix,
    biases: Vec<f64>,
    output_weights: RowMatrix,
    /// The member's linear part, with `linear` (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    linear_weights: Option<RowMatrix>,
}

impl MemberData {
    pub(super) fn of(m: &Layers) -> Self {
        // Shared clones: no copy of the weights.
        Self {
            input_weights: m.input_weights.clone(),
            biases: m.biases.clone(),
            output_weights: m.output_weights.clone(),
            linear_weights: m.linear_weights.clone(),
        }
    }
}

/// Member `m` has member 0's (`first`) shapes.
fn same_shape(first: &Layers, m: &Layers) -> Result<(), ElmError> {
    let shape = |what, want: &RowMatrix, got: &RowMatrix| {
        if (want.n_rows(), want.n_cols()) == (got.n_rows(), got.n_cols()) {
            Ok(())
        } else {
            Err(ElmError::Shape {
                what,
                expected: format!("{} x {}", want.n_rows(), want.n_cols()),
                found: format!("{} x {}", got.n_rows(), got.n_cols()),
            })
        }
    };
    shape(
        "members.input_weights",
        &first.input_weights,
        &m.input_weights,
    )?;
    shape(
        "members.output_weights",
        &first.output_weights,
        &m.output_weights,
    )?;
    if m.biases.len() != first.biases.len() {
        return Err(ElmError::Shape {
            what: "members.biases",
            expected: first.biases.len().to_string(),
            found: m.biases.len().to_string(),
        });
    }
    Ok(())
}

/// The members of a file checked against member 0 (`first`): as many as
/// `params.ensemble() - 1`, each of member 0's shapes, every value finite.
pub(super) fn members_from_file(
    params: &ElmValidParams,
    first: &Layers,
    members: Vec<MemberData>,
) -> Result<Vec<Layers>, ElmError> {
    if members.len() + 1 != params.ensemble() {
        return Err(ElmError::Shape {
            what: "members",
            expected: format!("{} members (ensemble - 1)", params.ensemble() - 1),
            found: members.len().to_string(),
        });
    }
    members
        .into_iter()
        .map(|m| {
            check_matrix("members.input_weights", &m.input_weights)?;
            check_matrix("members.output_weights", &m.output_weights)?;
            let l = m.biases.len();
            let biases = RowMatrix::from_vec(1, l, m.biases).expect("l values");
            check_matrix("members.biases", &biases)?;
            if let Some(w) = &m.linear_weights {
                check_matrix("members.linear_weights", w)?;
            }
            let shape = |w: &Option<RowMatrix>| w.as_ref().map(|w| (w.n_rows(), w.n_cols()));
            if shape(&m.linear_weights) != shape(&first.linear_weights) {
                return Err(ElmError::Shape {
                    what: "members.linear_weights",
                    expected: match shape(&first.linear_weights) {
                        Some((r, c)) => format!("{r} x {c}, as member 0's"),
                        None => "none, as member 0 has none".into(),
                    },
                    found: match shape(&m.linear_weights) {
                        Some((r, c)) => format!("{r} x {c}"),
                        None => "none".into(),
                    },
                });
            }
            let layers = Layers::new(
                first.activation,
                m.input_weights,
                biases.into_vec(),
                m.output_weights,
            )
            .with_linear(m.linear_weights);
            same_shape(first, &layers)?;
            Ok(layers)
        })
        .collect()
}

impl Elm {
    /// An ensemble of already fitted ELMs (or ensembles) of the same shapes
    /// and training inputs, say the sweep's repeats or one ELM twice: the
    /// first one's hyperparameters with `ensemble` set to the number of
    /// members. The members need not follow the `seed + i` rule; the file
    /// stores each one's weights.
    pub fn from_members(members: Vec<Elm>) -> Result<Elm, ElmError> {
        let mut it = members.into_iter();
        let Some(first) = it.next() else {
            return Err(ElmError::BadEnsemble(0));
        };
        let mut rest = first.ensemble_members().to_vec();
        for m in it {
            if m.params().activation() != first.params().activation() {
                return Err(ElmError::Shape {
                    what: "members' activation",
                    expected: first.params().activation().name().into(),
                    found: m.params().activation().name().into(),
                });
            }
            if m.train_inputs() != first.train_inputs() {
                return Err(ElmError::Shape {
                    what: "members' training inputs",
                    expected: "the first member's rows".into(),
                    found: "other rows".into(),
                });
            }
            for layers in std::iter::once(m.first_layers()).chain(m.ensemble_members()) {
                same_shape(first.first_layers(), layers)?;
                rest.push(layers.clone());
            }
        }
        let params = ElmParams::from(*first.params())
            .ensemble(rest.len() + 1)
            .check()?;
        Ok(first.with_members(params, rest))
    }
}
