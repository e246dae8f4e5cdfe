//! The EM tracker (trakSTAR 2 in the paper): a bias drawn once per session plus
//! white Gaussian jitter at every sample.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Noise source of one tracking session; the bias is fixed by the seed.
#[derive(Debug, Clone)]
pub struct Tracker {
    bias_mm: [f64; 3],
    jitter_sigma_mm: f64,
    rng: ChaCha8Rng,
}

impl Tracker {
    /// `bias_rms_mm` and `jitter_rms_mm` are RMS lengths of 3-D vectors, so each
    /// axis gets `rms / sqrt(3)`.
    pub fn new(bias_rms_mm: f64, jitter_rms_mm: f64, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = bias_rms_mm / 3f64.sqrt();
        let mut bias_mm = [0.0; 3];
        for b in &mut bias_mm {
            let n: f64 = StandardNormal.sample(&mut rng);
            *b = s * n;
        }
        Self {
            bias_mm,
            jitter_sigma_mm: jitter_rms_mm / 3f64.sqrt(),
            rng,
        }
    }

    /// This session's bias vector.
    pub fn bias_mm(&self) -> [f64; 3] {
        self.bias_mm
    }

    /// One reading of a tip at `true_mm`.
    pub fn measure(&mut self, true_mm: [f64; 3]) -> [f64; 3] {
        let mut out = true_mm;
        for (o, b) in out.iter_mut().zip(self.bias_mm) {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            *o += b + self.jitter_sigma_mm * n;
        }
        out
    }
}
