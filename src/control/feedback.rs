//! Closed-loop tracking, the paper's stated future work: the learned IK stays the
//! feedforward, and a proportional-integral correction on the measured tip error
//! shifts the target the IK is asked for.
//!
//! Shifting the target rather than the commands maps the correction through the
//! learned model itself, which to first order is its local Jacobian, without
//! differentiating a KNN or GMR model numerically. Only y and z are corrected:
//! the insertion stage already closes its own loop on x.

use super::tracking::Controller;

/// Gains of the task-space PI correction.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeedbackConfig {
    /// Proportional gain (dimensionless: mm of target shift per mm of error).
    pub kp: f64,
    /// Integral gain, 1/s.
    pub ki_per_s: f64,
    /// Anti-windup: the correction's magnitude is capped at this, mm.
    pub max_correction_mm: f64,
}

impl Default for FeedbackConfig {
    /// Gains chosen by hand on the default robot (one tracker session, seed 5,
    /// over a 3 x 3 grid of kp and ki): the integral term must be fast against
    /// the 10 s lap (0.63 rad/s) yet slow against the tracker's white jitter at
    /// the 31 Hz control rate; a small proportional part damps it.
    fn default() -> Self {
        Self {
            kp: 0.3,
            ki_per_s: 6.0,
            max_correction_mm: 15.0,
        }
    }
}

impl FeedbackConfig {
    /// Checks the gains, naming the field to change.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [
            ("kp", self.kp),
            ("ki_per_s", self.ki_per_s),
            ("max_correction_mm", self.max_correction_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "feedback {name} = {v}: expected a finite number >= 0"
                ));
            }
        }
        Ok(())
    }
}

/// PI correction of the IK target from the measured tip error.
#[derive(Debug, Clone)]
pub struct PiFeedback {
    cfg: FeedbackConfig,
    dt_s: f64,
    integral_mm: [f64; 2],
    /// The reference the previous command aimed at: the measurement answers it.
    last_reference_mm: Option<[f64; 3]>,
}

impl PiFeedback {
    /// A controller for control period `dt_s`.
    pub fn new(cfg: FeedbackConfig, dt_s: f64) -> Self {
        Self {
            cfg,
            dt_s,
            integral_mm: [0.0; 2],
            last_reference_mm: None,
        }
    }
}

impl Controller for PiFeedback {
    fn ik_target(
        &mut self,
        _t_s: f64,
        reference_mm: [f64; 3],
        measured_mm: Option<[f64; 3]>,
    ) -> [f64; 3] {
        let mut correction = [0.0; 2];
        if let (Some(m), Some(r)) = (measured_mm, self.last_reference_mm) {
            for k in 0..2 {
                let e = r[k + 1] - m[k + 1];
                self.integral_mm[k] += self.cfg.ki_per_s * self.dt_s * e;
                correction[k] = self.cfg.kp * e + self.integral_mm[k];
            }
            let norm = correction[0].hypot(correction[1]);
            if norm > self.cfg.max_correction_mm {
                let s = self.cfg.max_correction_mm / norm;
                correction.iter_mut().for_each(|c| *c *= s);
                // Anti-windup: the integral never holds more than the cap allows.
                self.integral_mm.iter_mut().for_each(|i| *i *= s);
            }
        }
        self.last_reference_mm = Some(reference_mm);
        [
            reference_mm[0],
            reference_mm[1] + correction[0],
            reference_mm[2] + correction[1],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_error_is_integrated_away_in_y_and_z_only() {
        let mut c = PiFeedback::new(
            FeedbackConfig {
                kp: 0.0,
                ki_per_s: 1.0,
                max_correction_mm: 100.0,
            },
            0.1,
        );
        let r = [45.0, 10.0, 0.0];
        let first = c.ik_target(0.0, r, None);
        assert_eq!(first, r);
        // The tip sits 2 mm short in y: the target must grow by ki*dt*2 per step.
        let mut t = r;
        for _ in 0..10 {
            t = c.ik_target(0.0, r, Some([40.0, 8.0, 0.0]));
        }
        assert!((t[1] - (10.0 + 10.0 * 0.1 * 2.0)).abs() < 1e-12, "{t:?}");
        assert_eq!(t[0], 45.0);
        assert_eq!(t[2], 0.0);
    }

    #[test]
    fn correction_is_capped() {
        let cfg = FeedbackConfig {
            kp: 1.0,
            ki_per_s: 10.0,
            max_correction_mm: 3.0,
        };
        let mut c = PiFeedback::new(cfg, 0.1);
        let r = [45.0, 0.0, 0.0];
        c.ik_target(0.0, r, None);
        for _ in 0..50 {
            let t = c.ik_target(0.0, r, Some([45.0, -20.0, -20.0]));
            assert!((t[1].hypot(t[2])) <= 3.0 + 1e-12);
        }
        assert!(cfg.check().is_ok());
        assert!(FeedbackConfig { kp: -1.0, ..cfg }.check().is_err());
    }
}
