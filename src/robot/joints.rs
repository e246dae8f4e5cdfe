//! The spherical joints themselves (paper: nonlinearity "from the
//! interaction of two adjacent joints", "friction introduced by tendon and
//! joint surface").
//!
//! * **Joint-surface friction**: the tendons press the vertebrae together
//!   with the sum of their tensions at the joint; sliding of the spherical
//!   surfaces resists rotation with a Coulomb moment
//!   `M_f = mu_j * r_c * sum_i T_ik`. A joint whose elastic equilibrium bend
//!   `b_el` lies within `M_f / k_j` of its previous bend does not move;
//!   otherwise it moves to the edge of that disc around `b_el` (a 2-D play
//!   operator per joint): reversals leave the joints where they were.
//! * **Adjacent-joint coupling**: the silicone tube runs continuously through
//!   the joints, so a joint's bend drags its neighbour: each joint's bend is
//!   `(1 - c) b_el + c b_prev_joint`, the previous (baseward) joint's bend.
//!   The coupling is one-sided so the base-to-tip pass stays explicit; a
//!   uniform bend is unchanged except near the base, where the first joints
//!   take less (the tube is clamped straight at the base).

use serde::{Deserialize, Serialize};

use super::errors::RobotError;

/// `[joints]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointParams {
    /// Coulomb coefficient of the joint surfaces.
    pub surface_friction_coefficient: f64,
    /// Radius of the contact surface (the moment arm of its friction), mm.
    pub contact_radius_mm: f64,
    /// Fraction of the baseward joint's bend each joint takes on, in [0, 1).
    pub coupling: f64,
}

impl Default for JointParams {
    fn default() -> Self {
        Self {
            surface_friction_coefficient: 0.01,
            contact_radius_mm: 3.75,
            coupling: 0.2,
        }
    }
}

impl JointParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        let bad = |field: &'static str, v: f64, allowed: &str| RobotError::InvalidField {
            field,
            value: v.to_string(),
            allowed: allowed.into(),
        };
        let mu = self.surface_friction_coefficient;
        if !(mu.is_finite() && (0.0..=1.0).contains(&mu)) {
            return Err(bad("joints.surface_friction_coefficient", mu, "0 ..= 1"));
        }
        let r = self.contact_radius_mm;
        if !(r.is_finite() && r > 0.0 && r <= 1e3) {
            return Err(bad("joints.contact_radius_mm", r, "(0, 1000] mm"));
        }
        let c = self.coupling;
        if !(c.is_finite() && (0.0..0.95).contains(&c)) {
            return Err(bad(
                "joints.coupling",
                c,
                "0 ..< 0.95 (at 1 no joint would bend but the first)",
            ));
        }
        Ok(())
    }
}
