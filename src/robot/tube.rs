//! The movable rigid constraint tube inside the elastic tube (paper, 2.1):
//! pushed into the bending section from its base, it holds straight the
//! joints it covers, so its position sets the length of the bending portion.
//!
//! A joint wholly inside the tube does not bend; the joint at the tube's end
//! keeps the free fraction of its pitch as a fraction of its compliance, so
//! the bend changes continuously with the tube position.

use serde::{Deserialize, Serialize};

use super::errors::RobotError;

/// `[constraint_tube]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintTubeParams {
    /// How far the tube's end reaches into the bending section from its
    /// base, mm, at the start of a run (0: every joint free, the paper's section).
    pub position_mm: f64,
}

impl Default for ConstraintTubeParams {
    fn default() -> Self {
        Self { position_mm: 0.0 }
    }
}

impl ConstraintTubeParams {
    pub(crate) fn check(&self, bending_length_mm: f64) -> Result<(), RobotError> {
        check_position(self.position_mm, bending_length_mm)
    }
}

/// A tube position must lie in `[0, bending length)`: at the full length
/// nothing would bend.
pub(crate) fn check_position(position_mm: f64, bending_length_mm: f64) -> Result<(), RobotError> {
    if position_mm.is_finite() && position_mm >= 0.0 && position_mm < bending_length_mm {
        Ok(())
    } else {
        Err(RobotError::InvalidField {
            field: "constraint_tube.position_mm",
            value: position_mm.to_string(),
            allowed: format!(
                "0 ..< {bending_length_mm} mm (the bending length, n_joints * joint_pitch_mm)"
            ),
        })
    }
}

/// Free fraction of each joint's compliance with the tube's end at `position_mm`:
/// joint `k` spans `[k p, (k + 1) p]` from the section's base.
pub(crate) fn free_fractions(position_mm: f64, pitch_mm: f64, out: &mut [f64]) {
    for (k, f) in out.iter_mut().enumerate() {
        *f = (((k + 1) as f64 * pitch_mm - position_mm) / pitch_mm).clamp(0.0, 1.0);
    }
}
