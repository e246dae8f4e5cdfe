//! Driving the robot with a model whose columns are named otherwise than
//! `collect` names them: a mapping says which model input is the robot's x, y
//! and z, and which model output is its right and left servo.

use super::errors::ColumnMapError;
use crate::dataset::collect::{SERVO_COLUMNS, TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS};
use crate::learn::Regressor;
use crate::learn::model::{History, IkModel, MAX_IO};

/// Where each robot quantity sits among the model's columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColumnMap {
    /// `tip_at[a]`: the model input holding the robot's tip axis `a` (x, y, z).
    pub tip_at: [usize; 3],
    /// `command_at[s]`: the model output giving the robot's servo `s` (right, left).
    pub command_at: [usize; 2],
}

fn positions<const N: usize, S: AsRef<str>>(
    flag: &'static str,
    side: &'static str,
    robot: &[&str; N],
    mapped: &[S],
    model: &[String],
) -> Result<[usize; N], ColumnMapError> {
    let columns = || model.join(",");
    if mapped.len() != N {
        return Err(ColumnMapError::WrongCount {
            flag,
            given: mapped.len(),
            expected: N,
            robot: robot.join(","),
        });
    }
    let mut at = [0; N];
    for (k, name) in mapped.iter().enumerate() {
        let name = name.as_ref();
        if mapped[..k].iter().any(|m| m.as_ref() == name) {
            return Err(ColumnMapError::Repeated {
                flag,
                name: name.to_string(),
            });
        }
        at[k] = model
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| ColumnMapError::NotInModel {
                flag,
                name: name.to_string(),
                side,
                columns: columns(),
            })?;
    }
    // Every model column must be fed (inputs) or used (outputs): a model with a
    // fourth input would be given nothing for it.
    if model.len() != N {
        return Err(ColumnMapError::Unmapped {
            flag,
            side,
            columns: columns(),
            n_model: model.len(),
            n_mapped: N,
        });
    }
    Ok(at)
}

/// Refuses a model to drive the robot unmapped unless it maps the tip
/// (`collect`'s measured or true columns) to the servos (`right,left`), in
/// that order: the first three inputs are then the robot's x, y and z.
pub fn check_robot_columns(model: &IkModel) -> Result<(), ColumnMapError> {
    let (inputs, outputs) = (model.input_columns(), model.output_columns());
    let tip_ok = [TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS]
        .iter()
        .any(|t| inputs == t);
    if tip_ok && *outputs == SERVO_COLUMNS {
        return Ok(());
    }
    Err(ColumnMapError::NotTheRobots {
        measured: TIP_MEASURED_COLUMNS.join(","),
        true_tip: TIP_TRUE_COLUMNS.join(","),
        servos: SERVO_COLUMNS.join(","),
        inputs: inputs.join(","),
        outputs: outputs.join(","),
    })
}

impl ColumnMap {
    /// The map of `model` onto the robot from `--tip-columns` and
    /// `--command-columns`: a side not given keeps `collect`'s names (the
    /// measured or the true tip, whichever the model has).
    pub fn for_model(
        model: &IkModel,
        tip: Option<&[String]>,
        commands: Option<&[String]>,
    ) -> Result<Self, ColumnMapError> {
        let (inputs, outputs) = (model.input_columns(), model.output_columns());
        let own = |names: &[&str]| names.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        let tip = match tip {
            Some(t) => t.to_vec(),
            None => own(&[TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS]
                .into_iter()
                .find(|t| inputs == t)
                .unwrap_or(TIP_MEASURED_COLUMNS)),
        };
        let commands = commands.map_or_else(|| own(&SERVO_COLUMNS), <[String]>::to_vec);
        Self::new(inputs, outputs, &tip, &commands)
    }

    /// Maps the model's `inputs` and `outputs` onto the robot: `tip[a]` names
    /// the input that is the robot's tip axis `a`, `commands[s]` the output
    /// that is its servo `s`. Every model column must be mapped, once.
    pub fn new<S: AsRef<str>>(
        inputs: &[String],
        outputs: &[String],
        tip: &[S],
        commands: &[S],
    ) -> Result<Self, ColumnMapError> {
        Ok(Self {
            tip_at: positions("tip-columns", "inputs", &["x", "y", "z"], tip, inputs)?,
            command_at: positions(
                "command-columns",
                "outputs",
                &["right", "left"],
                commands,
                outputs,
            )?,
        })
    }
}

/// A model seen through a [`ColumnMap`]: takes the robot's `(x, y, z)`, then
/// its history inputs in the robot's order (`History::fill_query`'s, with
/// `right, left` and `x, y, z`), gives its `(right, left)`. Allocates nothing
/// per query.
pub struct Mapped<'a> {
    inner: &'a dyn Regressor,
    map: ColumnMap,
    history: History,
}

impl<'a> Mapped<'a> {
    /// `inner` must have three inputs and two outputs (as a [`ColumnMap`] built
    /// from its columns guarantees).
    pub fn new(inner: &'a dyn Regressor, map: ColumnMap) -> Self {
        Self::with_history(inner, map, History::none())
    }

    /// A model whose query is its three tip inputs, then `history`'s inputs
    /// in its own column order: each history term's block is routed as the
    /// tip (previous tip, direction, tangent) or the command (previous
    /// command) is.
    pub fn with_history(inner: &'a dyn Regressor, map: ColumnMap, history: History) -> Self {
        assert_eq!(
            (inner.n_inputs(), inner.n_outputs()),
            (3 + history.width(3, 2), 2)
        );
        Self {
            inner,
            map,
            history,
        }
    }
}

impl Regressor for Mapped<'_> {
    fn n_inputs(&self) -> usize {
        self.inner.n_inputs()
    }
    fn n_outputs(&self) -> usize {
        2
    }
    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        let mut x = [0.0; MAX_IO];
        let (tip, command) = (&self.map.tip_at[..], &self.map.command_at[..]);
        let h = self.history;
        // The query's blocks in `History::fill_query`'s order.
        let blocks = [
            (true, tip),
            (h.prev_command, command),
            (h.prev_tip, tip),
            (h.direction, tip),
            (h.tangent, tip),
        ];
        let mut k = 0;
        for (_, at) in blocks.iter().filter(|(on, _)| *on) {
            for (robot, &j) in at.iter().enumerate() {
                x[k + j] = input[k + robot];
            }
            k += at.len();
        }
        let mut y = [0.0; 2];
        self.inner.predict_into(&x[..k], &mut y);
        for (servo, &j) in self.map.command_at.iter().enumerate() {
            output[servo] = y[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(a, b, c) -> (a + 10 b, 100 c)`, so any permutation shows.
    struct Probe;
    impl Regressor for Probe {
        fn n_inputs(&self) -> usize {
            3
        }
        fn n_outputs(&self) -> usize {
            2
        }
        fn predict_into(&self, i: &[f64], o: &mut [f64]) {
            o[0] = i[0] + 10.0 * i[1];
            o[1] = 100.0 * i[2];
        }
    }

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn permuted_columns_are_routed_to_the_right_axes() {
        // Model inputs (pz, px, py), outputs (l, r).
        let map = ColumnMap::new(
            &s(&["pz", "px", "py"]),
            &s(&["l", "r"]),
            &["px", "py", "pz"],
            &["r", "l"],
        )
        .unwrap();
        assert_eq!(map.tip_at, [1, 2, 0]);
        assert_eq!(map.command_at, [1, 0]);
        let m = Mapped::new(&Probe, map);
        let mut out = [0.0; 2];
        // Robot (x, y, z) = (1, 2, 3) -> model (pz, px, py) = (3, 1, 2).
        m.predict_into(&[1.0, 2.0, 3.0], &mut out);
        // Model (l, r) = (3 + 10, 200): right = r = 200, left = l = 13.
        assert_eq!(out, [200.0, 13.0]);
    }

    #[test]
    fn bad_mappings_are_refused_naming_the_flag_and_column() {
        let (i, o) = (s(&["a", "b", "c"]), s(&["r", "l"]));
        let e = ColumnMap::new(&i, &o, &["a", "b"], &["r", "l"]).unwrap_err();
        assert!(e.to_string().contains("--tip-columns: 2 names"), "{e}");
        let e = ColumnMap::new(&i, &o, &["a", "b", "d"], &["r", "l"]).unwrap_err();
        assert!(
            e.to_string().contains("'d'") && e.to_string().contains("a,b,c"),
            "{e}"
        );
        let e = ColumnMap::new(&i, &o, &["a", "a", "b"], &["r", "l"]).unwrap_err();
        assert!(matches!(e, ColumnMapError::Repeated { .. }), "{e}");
        let e =
            ColumnMap::new(&i, &s(&["r", "l", "q"]), &["a", "b", "c"], &["r", "l"]).unwrap_err();
        assert!(
            matches!(e, ColumnMapError::Unmapped { n_model: 3, .. }),
            "{e}"
        );
    }
}
