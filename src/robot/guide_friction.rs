//! What makes the guide friction coefficient differ from step to step.
//!
//! * **Stick-slip**: static friction exceeds kinetic. Each tendon carries a
//!   stick state `sigma` in [0, 1]: it grows toward 1 while the tendon dwells
//!   (`1 - exp(-dt / stick_time_s)` per step, the contact ageing of polymer
//!   on metal) and is wiped out by sliding (`exp(-|du| / slip_distance_mm)`).
//!   The coefficient is `mu (1 + (static_ratio - 1) sigma)`: a tendon that
//!   stopped, at a reversal, needs the static friction to break away; once it
//!   slides the friction drops. Slow motion slides with more friction than
//!   fast motion (velocity weakening), so the shape depends on the speed and
//!   the dwell history, not only on the command.
//! * **Friction variation**: the coefficient wanders along the run
//!   (temperature, humidity, wear of the guides): a seeded Ornstein-Uhlenbeck
//!   factor `1 + v` per tendon, `v` of RMS `relative_rms` and correlation time
//!   `correlation_time_s`, clipped to three RMS.

use rand_distr::{Distribution, StandardNormal};

use super::errors::RobotError;
use serde::{Deserialize, Serialize};

/// `[stick_slip]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StickSlipParams {
    /// Static over kinetic friction coefficient, >= 1.
    pub static_ratio: f64,
    /// Sliding distance that breaks the static bond, mm.
    pub slip_distance_mm: f64,
    /// Dwell time over which the static bond re-forms, s.
    pub stick_time_s: f64,
}

impl Default for StickSlipParams {
    fn default() -> Self {
        Self {
            static_ratio: 1.3,
            slip_distance_mm: 0.05,
            stick_time_s: 0.5,
        }
    }
}

/// `[friction_variation]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionVariationParams {
    /// RMS of the relative change of the guide friction coefficient.
    pub relative_rms: f64,
    /// Correlation time of the change, s.
    pub correlation_time_s: f64,
}

impl Default for FrictionVariationParams {
    fn default() -> Self {
        Self {
            relative_rms: 0.1,
            correlation_time_s: 30.0,
        }
    }
}

fn bad(field: &'static str, v: f64, allowed: &str) -> RobotError {
    RobotError::InvalidField {
        field,
        value: v.to_string(),
        allowed: allowed.into(),
    }
}

impl StickSlipParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        let r = self.static_ratio;
        if !(r.is_finite() && (1.0..=3.0).contains(&r)) {
            return Err(bad("stick_slip.static_ratio", r, "1 ..= 3"));
        }
        for (field, v, unit) in [
            ("stick_slip.slip_distance_mm", self.slip_distance_mm, "mm"),
            ("stick_slip.stick_time_s", self.stick_time_s, "s"),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1e6) {
                return Err(bad(field, v, &format!("(0, 1e6] {unit}")));
            }
        }
        Ok(())
    }

    /// The stick state after a step of `dt_s` in which the tendon slid `slide_mm`.
    pub(crate) fn advance(&self, sigma: f64, slide_mm: f64, dt_s: f64) -> f64 {
        let wiped = sigma * (-slide_mm.abs() / self.slip_distance_mm).exp();
        1.0 - (1.0 - wiped) * (-dt_s / self.stick_time_s).exp()
    }

    pub(crate) fn factor(&self, sigma: f64) -> f64 {
        1.0 + (self.static_ratio - 1.0) * sigma
    }
}

impl FrictionVariationParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        let r = self.relative_rms;
        if !(r.is_finite() && (0.0..=0.3).contains(&r)) {
            return Err(bad(
                "friction_variation.relative_rms",
                r,
                "0 ..= 0.3 (clipped at three RMS, the coefficient stays positive)",
            ));
        }
        let t = self.correlation_time_s;
        if !(t.is_finite() && t > 0.0 && t <= 1e6) {
            return Err(bad(
                "friction_variation.correlation_time_s",
                t,
                "(0, 1e6] s",
            ));
        }
        Ok(())
    }

    /// Largest factor the variation can reach.
    pub(crate) fn max_factor(&self) -> f64 {
        1.0 + 3.0 * self.relative_rms
    }

    /// One exact Ornstein-Uhlenbeck step of the relative change `v`.
    pub(crate) fn advance(&self, v: f64, dt_s: f64, rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
        let a = (-dt_s / self.correlation_time_s).exp();
        let n: f64 = StandardNormal.sample(rng);
        let lim = 3.0 * self.relative_rms;
        (a * v + self.relative_rms * (1.0 - a * a).sqrt() * n).clamp(-lim, lim)
    }
}
