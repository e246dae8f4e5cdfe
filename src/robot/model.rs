//! The validated, immutable robot: parameters plus the constants derived from them.

use std::path::Path;

use super::distortion::DistortionField;
use super::errors::RobotError;
use super::params::{Effects, RobotParams};

/// Tendon compliance used when elasticity is switched off: small enough that the
/// tip differs from a rigid tendon by far less than 1e-6 mm, large enough that the
/// 4 x 4 Newton system stays well conditioned in the common-mode direction.
pub(crate) const RIGID_COMPLIANCE_MM_PER_N: f64 = 1e-9;

/// Tendon directions around the axis: 0, 90, 180, 270 degrees as `(y, z)` unit
/// vectors. Tendons 0/2 are the right servo's pair (x-y plane), 1/3 the left's (x-z plane).
pub(crate) const TENDON_DIR: [[f64; 2]; 4] = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];

/// A validated robot. Build it with [`RobotModel::new`] or [`RobotModel::from_toml_file`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    params: RobotParams,
    /// Drawn once from `tracker_distortion.field_seed`: a property of the setup.
    field: DistortionField,
}

impl RobotModel {
    /// Validates `params` (see [`RobotParams::check`]).
    pub fn new(params: RobotParams) -> Result<Self, RobotError> {
        params.check()?;
        let field = DistortionField::new(&params.tracker_distortion);
        Ok(Self { params, field })
    }

    /// Reads and validates a TOML robot description; every physical field is required.
    pub fn from_toml_file(path: &Path) -> Result<Self, RobotError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            RobotError::Parse { message, .. } => RobotError::Parse {
                path: path.to_path_buf(),
                message,
            },
            other => RobotError::InFile {
                path: path.to_path_buf(),
                source: Box::new(other),
            },
        })
    }

    /// Parses and validates a TOML robot description held in memory.
    pub fn from_toml_str(text: &str) -> Result<Self, RobotError> {
        let params: RobotParams = toml::from_str(text).map_err(|e| {
            // A field missing from the top level spans the whole document:
            // its position would point at line 1, which says nothing.
            let mut message = match e.span() {
                Some(span) if span.start > 0 => {
                    format!("{}: {}", toml_position(text, span.start), e.message())
                }
                _ => e.message().to_string(),
            };
            if e.message().starts_with("missing field") {
                // A description of someone's robot must not silently take
                // the paper's numbers, so say where the full list is.
                message.push_str(
                    " (every field is required: examples/robot.toml lists them with the paper's values)",
                );
            }
            RobotError::Parse {
                path: "<memory>".into(),
                message,
            }
        })?;
        Self::new(params)
    }

    /// The same robot with other effects switched on; refused like [`RobotModel::new`]
    /// when the combination cannot be simulated.
    pub fn with_effects(&self, effects: Effects) -> Result<Self, RobotError> {
        let mut params = self.params.clone();
        params.effects = effects;
        Self::new(params)
    }

    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    pub fn effects(&self) -> Effects {
        self.params.effects
    }

    pub fn n_joints(&self) -> usize {
        self.params.n_joints
    }

    /// Servo commands are clamped to `[-travel, travel]` degrees.
    pub fn servo_travel_deg(&self) -> f64 {
        self.params.servo_travel_deg
    }

    /// Stage commands are clamped to this `(min, max)` insertion range in mm.
    pub fn insertion_range_mm(&self) -> (f64, f64) {
        (self.params.insertion_min_mm, self.params.insertion_max_mm)
    }

    /// Length of the bending section, `n_joints * pitch`.
    pub fn bending_length_mm(&self) -> f64 {
        self.params.n_joints as f64 * self.params.joint_pitch_mm
    }

    /// Tendon displacement per radian of servo rotation (the pulley radius).
    pub(crate) fn pulley_mm_per_rad(&self) -> f64 {
        self.params.pulley_radius_mm
    }

    /// Compliance of the free part of a tendon (pulley to bending section), mm/N.
    pub(crate) fn free_compliance_mm_per_n(&self) -> f64 {
        if self.params.effects.tendon_elasticity {
            self.params.tendon_free_length_mm / self.params.tendon_axial_stiffness_n
        } else {
            RIGID_COMPLIANCE_MM_PER_N
        }
    }

    /// Compliance of the tendon over one joint pitch inside the bending section, mm/N.
    pub(crate) fn segment_compliance_mm_per_n(&self) -> f64 {
        if self.params.effects.tendon_elasticity {
            self.params.joint_pitch_mm / self.params.tendon_axial_stiffness_n
        } else {
            0.0
        }
    }

    /// The equilibrium of the straight robot with no pull, no friction
    /// direction and no weight: every tendon at `e0_i / C_0` (no less than
    /// zero with slack on), `e0_i` its pre-stretch less its creep.
    pub(crate) fn straight_tension_n(&self, creep_mm: &[f64; 4]) -> [f64; 4] {
        let c0 = self.free_compliance_mm_per_n()
            + self.n_joints() as f64 * self.segment_compliance_mm_per_n();
        let e0 = self.rest_stretch_per_tendon_mm(creep_mm);
        e0.map(|e| {
            let t = e / c0;
            if self.params.effects.slack {
                t.max(0.0)
            } else {
                t
            }
        })
    }

    /// `e0` of each tendon less the length it has gained by creep and wear.
    pub(crate) fn rest_stretch_per_tendon_mm(&self, creep_mm: &[f64; 4]) -> [f64; 4] {
        let e0 = self.rest_stretch_mm();
        std::array::from_fn(|i| e0 - creep_mm[i])
    }

    /// The tracker's distortion at `pos_mm` (zero with the effect off).
    pub(crate) fn distortion_mm(&self, pos_mm: [f64; 3]) -> [f64; 3] {
        if self.params.effects.tracker_distortion {
            self.field.error_mm(pos_mm)
        } else {
            [0.0; 3]
        }
    }

    /// Stretch of a straight, frictionless tendon at assembly pretension minus its
    /// loose length: the `e0` of docs/ROBOT.md, in mm.
    pub(crate) fn rest_stretch_mm(&self) -> f64 {
        let c0 = self.free_compliance_mm_per_n()
            + self.n_joints() as f64 * self.segment_compliance_mm_per_n();
        let slack = if self.params.effects.slack {
            self.params.tendon_initial_slack_mm
        } else {
            0.0
        };
        self.params.tendon_pretension_n * c0 - slack
    }
}

/// `line L, column C (`the line`)` for byte `at` of `text`: a wrong value is
/// found by its line, and the line names its key (the parser's own message
/// says only what was expected).
fn toml_position(text: &str, at: usize) -> String {
    let at = (0..=at.min(text.len()))
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0);
    let before = &text[..at];
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("").trim();
    format!(
        "line {}, column {} (`{line}`)",
        before.matches('\n').count() + 1,
        before[start..].chars().count() + 1
    )
}
