//! Closed-loop tracking, the paper's stated future work: the learned IK stays the
//! feedforward, and a proportional-integral correction on the measured tip error
//! shifts the target the IK is asked for.
//!
//! Shifting the target rather than the commands maps the correction through the
//! learned model itself, which to first order is its local Jacobian, without
//! differentiating a KNN or GMR model numerically. Only y and z are corrected:
//! the insertion stage already closes its own loop on x.
//!
//! A learned IK is only a model of the robot over its training inputs: a
//! target shifted past them is answered by extrapolation, which for an ELM's
//! sigmoids can be any command at all. Where part of the reference is out of
//! the robot's reach (a worn tendon pair shrinks the workspace) the error there
//! never goes away and the integral keeps growing, so
//! [`PiFeedback::within`] confines both the shifted target and the integral
//! to the box of the training inputs: the loop then stops at the edge of what
//! the model knows instead of winding up against what the robot cannot do.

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
    /// The IK's trusted inputs, lowest and highest per axis (x, y, z), mm.
    target_box_mm: Option<([f64; 3], [f64; 3])>,
}

impl PiFeedback {
    /// A controller for control period `dt_s`.
    pub fn new(cfg: FeedbackConfig, dt_s: f64) -> Self {
        Self {
            cfg,
            dt_s,
            integral_mm: [0.0; 2],
            last_reference_mm: None,
            target_box_mm: None,
        }
    }

    /// Confines the shifted target, and the integral with it, to the box
    /// `lo_mm..=hi_mm` (per axis x, y, z): for a learned IK, the range of its
    /// training inputs. The correction never moves the target out of the box,
    /// nor further out than the reference itself lies, so a reference the
    /// robot reaches is tracked as before and one it does not is approached
    /// only as far as the model's data go.
    pub fn within(mut self, lo_mm: [f64; 3], hi_mm: [f64; 3]) -> Self {
        self.target_box_mm = Some((lo_mm, hi_mm));
        self
    }

    /// The interval the correction along axis `axis` (1 = y, 2 = z) may take
    /// with the reference at `r_mm`: unbounded without a box.
    fn correction_range_mm(&self, axis: usize, r_mm: f64) -> (f64, f64) {
        match self.target_box_mm {
            Some((lo, hi)) => ((lo[axis] - r_mm).min(0.0), (hi[axis] - r_mm).max(0.0)),
            None => (f64::NEG_INFINITY, f64::INFINITY),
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
                // The current reference's room, not the last one's: the
                // correction is applied to it.
                let (lo, hi) = self.correction_range_mm(k + 1, reference_mm[k + 1]);
                let i = self.integral_mm[k] + self.cfg.ki_per_s * self.dt_s * e;
                // Anti-windup: the integral holds no more than the box lets
                // the target move, so it unwinds at once when the error turns.
                self.integral_mm[k] = i.clamp(lo, hi);
                correction[k] = (self.cfg.kp * e + self.integral_mm[k]).clamp(lo, hi);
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

    /// A reference the robot cannot reach: the tip stays 5 mm short in z for
    /// a long time. The target stops at the box's top, and once the error
    /// turns the correction turns with it at once: nothing was wound up.
    #[test]
    fn the_box_stops_the_target_and_the_integral_at_the_training_edge() {
        let cfg = FeedbackConfig {
            kp: 0.3,
            ki_per_s: 6.0,
            max_correction_mm: 15.0,
        };
        let (lo, hi) = ([0.0, -40.0, -30.0], [80.0, 40.0, 23.0]);
        let mut c = PiFeedback::new(cfg, 0.0325).within(lo, hi);
        let r = [45.0, 0.0, 20.0];
        c.ik_target(0.0, r, None);
        let mut t = r;
        for _ in 0..300 {
            t = c.ik_target(0.0, r, Some([45.0, 0.0, 15.0]));
            assert!(t[2] <= 23.0, "{t:?}");
        }
        assert_eq!(t[2], 23.0, "the loop goes as far as the data do");
        // The tip now overshoots by 1 mm: the target leaves the edge at once
        // and is below the reference within 20 steps, the time the integral
        // of the 3 mm room takes to unwind at ki e; an integral wound up to
        // the 15 mm cap would hold the target at the edge for about 75.
        let over = Some([45.0, 0.0, 21.0]);
        assert!(c.ik_target(0.0, r, over)[2] < 23.0);
        for _ in 0..19 {
            t = c.ik_target(0.0, r, over);
        }
        assert!(t[2] < 20.0, "{t:?}");
        assert_eq!(t[1], 0.0);
    }

    /// A reference outside the box is never pushed further out, but may be
    /// pulled in; without a box the loop is as before.
    #[test]
    fn a_reference_outside_the_box_is_not_pushed_further_out() {
        let cfg = FeedbackConfig {
            kp: 0.5,
            ki_per_s: 2.0,
            max_correction_mm: 15.0,
        };
        let (lo, hi) = ([0.0, -40.0, -30.0], [80.0, 40.0, 23.0]);
        let r = [45.0, 0.0, 26.0];
        let mut boxed = PiFeedback::new(cfg, 0.1).within(lo, hi);
        let mut free = PiFeedback::new(cfg, 0.1);
        boxed.ik_target(0.0, r, None);
        free.ik_target(0.0, r, None);
        let short = Some([45.0, 0.0, 22.0]);
        assert_eq!(boxed.ik_target(0.0, r, short)[2], 26.0);
        assert!(free.ik_target(0.0, r, short)[2] > 26.0);
        let over = Some([45.0, 0.0, 30.0]);
        assert!(boxed.ik_target(0.0, r, over)[2] < 26.0);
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
