//! The servos' position resolution and their encoders.
//!
//! A digital servo reaches only positions on its resolution grid: the output
//! is the command (after clamping) rounded to the nearest step. Its encoder
//! (the potentiometer on the output shaft, after the gears) reads the shaft
//! with white noise and the same resolution: the `right_enc`, `left_enc`
//! columns of `collect` are these readings, the paper's motor readings
//! `xi_m`, beside the commands.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::errors::RobotError;

/// `[servo]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// Position step of the servo and its encoder, deg.
    pub resolution_deg: f64,
    /// Standard deviation of the encoder's white noise, deg.
    pub encoder_noise_deg: f64,
}

impl Default for ServoParams {
    fn default() -> Self {
        Self {
            resolution_deg: 0.29,
            encoder_noise_deg: 0.15,
        }
    }
}

impl ServoParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        for (field, v, low_open) in [
            ("servo.resolution_deg", self.resolution_deg, true),
            ("servo.encoder_noise_deg", self.encoder_noise_deg, false),
        ] {
            let ok = v.is_finite() && v <= 10.0 && if low_open { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err(RobotError::InvalidField {
                    field,
                    value: v.to_string(),
                    allowed: if low_open {
                        "(0, 10] deg".into()
                    } else {
                        "0 ..= 10 deg".into()
                    },
                });
            }
        }
        Ok(())
    }
}

/// `deg` on a grid of `step` degrees.
pub(crate) fn quantise(deg: f64, step: f64) -> f64 {
    (deg / step).round() * step
}

/// One encoder reading of a shaft at `deg`.
pub(crate) fn read(
    deg: f64,
    params: &ServoParams,
    quantised: bool,
    noisy: bool,
    rng: &mut ChaCha8Rng,
) -> f64 {
    let mut r = deg;
    if noisy {
        let n: f64 = StandardNormal.sample(rng);
        r += params.encoder_noise_deg * n;
    }
    if quantised {
        r = quantise(r, params.resolution_deg);
    }
    r
}
