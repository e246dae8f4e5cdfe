//! The EM tracker's field distortion: a smooth, position-dependent error of
//! the reported position that grows with the distance from the transmitter
//! (metal near the setup and the field model's error; the trakSTAR's
//! accuracy figures are for an undistorted field).
//!
//! Per axis a sum of [`MODES`] random plane waves of wavelength
//! `wavelength_mm` (directions and phases drawn from `field_seed`, a property
//! of the setup, the same in every session), scaled so the error's RMS over
//! random positions is `rms_at_reference_mm` at `reference_distance_mm` from
//! the transmitter and grows as `(d / reference)^exponent`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::errors::RobotError;

/// Plane waves per axis.
pub const MODES: usize = 4;

/// `[tracker_distortion]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerDistortionParams {
    /// Transmitter position in the robot frame, mm.
    pub transmitter_mm: [f64; 3],
    /// RMS of the 3-D error at the reference distance, mm.
    pub rms_at_reference_mm: f64,
    pub reference_distance_mm: f64,
    /// Growth exponent of the error with distance.
    pub exponent: f64,
    /// Spatial wavelength of the distortion, mm.
    pub wavelength_mm: f64,
    /// Seeds the field (a property of the setup, not of a session).
    pub field_seed: u64,
}

impl Default for TrackerDistortionParams {
    fn default() -> Self {
        Self {
            transmitter_mm: [45.0, 0.0, -300.0],
            rms_at_reference_mm: 0.5,
            reference_distance_mm: 300.0,
            exponent: 3.0,
            wavelength_mm: 150.0,
            field_seed: 0,
        }
    }
}

impl TrackerDistortionParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        let bad = |field: &'static str, v: String, allowed: &str| RobotError::InvalidField {
            field,
            value: v,
            allowed: allowed.into(),
        };
        if !self
            .transmitter_mm
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 1e4)
        {
            return Err(bad(
                "tracker_distortion.transmitter_mm",
                format!("{:?}", self.transmitter_mm),
                "finite, within 1e4 mm of the origin",
            ));
        }
        for (field, v, hi, allowed) in [
            (
                "tracker_distortion.rms_at_reference_mm",
                self.rms_at_reference_mm,
                100.0,
                "0 ..= 100 mm",
            ),
            ("tracker_distortion.exponent", self.exponent, 6.0, "0 ..= 6"),
        ] {
            if !(v.is_finite() && (0.0..=hi).contains(&v)) {
                return Err(bad(field, v.to_string(), allowed));
            }
        }
        for (field, v) in [
            (
                "tracker_distortion.reference_distance_mm",
                self.reference_distance_mm,
            ),
            ("tracker_distortion.wavelength_mm", self.wavelength_mm),
        ] {
            if !(v.is_finite() && (1.0..=1e5).contains(&v)) {
                return Err(bad(field, v.to_string(), "1 ..= 1e5 mm"));
            }
        }
        Ok(())
    }
}

/// The drawn field: per axis and mode a wave vector (rad/mm) and a phase.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DistortionField {
    wave: [[[f64; 3]; MODES]; 3],
    phase: [[f64; MODES]; 3],
    /// Amplitude of each wave at the reference distance.
    amp_mm: f64,
    transmitter_mm: [f64; 3],
    reference_distance_mm: f64,
    exponent: f64,
}

impl DistortionField {
    pub(crate) fn new(p: &TrackerDistortionParams) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(p.field_seed ^ 0x7d15_7041_f1e1_d000);
        let k = std::f64::consts::TAU / p.wavelength_mm;
        let mut wave = [[[0.0; 3]; MODES]; 3];
        let mut phase = [[0.0; MODES]; 3];
        for axis in 0..3 {
            for m in 0..MODES {
                let mut d = [0.0f64; 3];
                for v in &mut d {
                    *v = StandardNormal.sample(&mut rng);
                }
                let n = d.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
                wave[axis][m] = d.map(|v| k * v / n);
                let u: f64 = StandardNormal.sample(&mut rng);
                phase[axis][m] = u * std::f64::consts::PI;
            }
        }
        // Each wave has mean square a^2 / 2 over random positions; 3 axes of
        // MODES waves give 3 MODES a^2 / 2 = rms^2.
        let amp_mm = p.rms_at_reference_mm * (2.0 / (3.0 * MODES as f64)).sqrt();
        Self {
            wave,
            phase,
            amp_mm,
            transmitter_mm: p.transmitter_mm,
            reference_distance_mm: p.reference_distance_mm,
            exponent: p.exponent,
        }
    }

    /// The error the tracker adds at `pos_mm`.
    pub(crate) fn error_mm(&self, pos_mm: [f64; 3]) -> [f64; 3] {
        let d = (0..3)
            .map(|a| (pos_mm[a] - self.transmitter_mm[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        let scale = self.amp_mm * (d / self.reference_distance_mm).powf(self.exponent);
        let mut out = [0.0; 3];
        for (axis, o) in out.iter_mut().enumerate() {
            let mut s = 0.0;
            for m in 0..MODES {
                let w = self.wave[axis][m];
                s += (w[0] * pos_mm[0] + w[1] * pos_mm[1] + w[2] * pos_mm[2] + self.phase[axis][m])
                    .sin();
            }
            *o = scale * s;
        }
        out
    }
}
