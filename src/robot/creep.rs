//! Tendon creep and wear: the tendons lengthen with use, so the loose length
//! grows and the robot drifts (the paper: tendon slack "is likely to happen
//! after the system has been run for a certain time").
//!
//! Two terms per tendon, both permanent (carried in [`super::RobotState`]
//! and saved with it): viscous creep of the polymer line, proportional to
//! the tension and the time under it, and bedding-in/wear where the line
//! slides over the guides, proportional to the sliding distance. The added
//! length subtracts from the pre-stretch `e0` of docs/ROBOT.md.

use serde::{Deserialize, Serialize};

use super::errors::RobotError;

/// `[tendon_creep]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TendonCreepParams {
    /// Lengthening per hour under one newton, mm/(N h).
    pub creep_mm_per_n_h: f64,
    /// Lengthening per metre slid over the guides, mm/m.
    pub wear_mm_per_m: f64,
}

impl Default for TendonCreepParams {
    fn default() -> Self {
        Self {
            creep_mm_per_n_h: 0.8,
            wear_mm_per_m: 0.1,
        }
    }
}

impl TendonCreepParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        for (field, v, unit) in [
            (
                "tendon_creep.creep_mm_per_n_h",
                self.creep_mm_per_n_h,
                "mm/(N h)",
            ),
            ("tendon_creep.wear_mm_per_m", self.wear_mm_per_m, "mm/m"),
        ] {
            if !(v.is_finite() && (0.0..=1e3).contains(&v)) {
                return Err(RobotError::InvalidField {
                    field,
                    value: v.to_string(),
                    allowed: format!("0 ..= 1000 {unit}"),
                });
            }
        }
        Ok(())
    }

    /// Length gained by one tendon in a step of `dt_s` at `tension_n`, sliding `slide_mm`.
    pub(crate) fn growth_mm(&self, tension_n: f64, dt_s: f64, slide_mm: f64) -> f64 {
        self.creep_mm_per_n_h * tension_n.max(0.0) * dt_s / 3600.0
            + self.wear_mm_per_m * slide_mm.abs() / 1000.0
    }
}
