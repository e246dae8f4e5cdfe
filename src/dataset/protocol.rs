//! Collection protocols beyond the paper's: data that shows both branches of
//! each hysteresis loop (issue 18).
//!
//! The paper's protocol turns the bending direction one way at one speed, so a
//! model trained on it sees each hysteresis loop on one branch only. Two more:
//!
//! - **bidirectional**: the paper's grid of bends and stage positions, each
//!   direction sweep run forward (`phi` from 0 to 2 pi) and then back (2 pi
//!   to 0), once at each speed of `speeds` (multiples of the paper's
//!   0.628 rad/s), in that order.
//! - **babble**: a seeded smooth random excitation: each component of the
//!   bend vector `theta (cos phi, sin phi)` and the stage position is a sum of
//!   [`BABBLE_TERMS`] sines of random frequency (0.5 to 2 sweeps per paper
//!   sweep period), amplitude and phase, so the motion reverses at random
//!   times and places; the bend is capped at `max_bend_rad`. The protocol's
//!   duration is the paper's, split into equal parts played at each speed of
//!   `speeds` (the excitation's time runs `speed` times faster, and stays
//!   continuous from one part to the next).
//!
//! The commands follow from the constant-curvature map, as the paper's do
//! ([`crate::kinematics::cc::command_for`]). A protocol's duration is fixed by
//! its knobs; `samples` spread over it set the sample period, and
//! [`Protocol::default_samples`] keeps the paper's 32.5 ms.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::collect::{CollectError, CollectParams};
use crate::kinematics::cc;
use crate::robot::{RobotModel, ServoCommand};

/// Sines per component of the babble.
pub const BABBLE_TERMS: usize = 3;
/// Most speeds one protocol takes.
pub const MAX_SPEEDS: usize = 16;
/// The names `collect --protocol` accepts.
pub const PROTOCOL_NAMES: [&str; 3] = ["paper", "bidirectional", "babble"];

/// The babble draws from its own ChaCha stream of the collection's seed, so
/// the tracker's noise (stream 0 of the same seed) is the paper protocol's.
const BABBLE_STREAM: u64 = 0xBAB;

/// Which commands a collection sends.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Protocol {
    /// The paper's sweep (section 4.2): one direction, one speed.
    #[default]
    Paper,
    /// Each direction sweep forward, then back, at each of `speeds` (x 0.628 rad/s).
    Bidirectional { speeds: Vec<f64> },
    /// Seeded smooth random excitation with reversals, at each of `speeds`.
    Babble { speeds: Vec<f64> },
}

impl Protocol {
    /// The protocol named `name` ([`PROTOCOL_NAMES`]) at `speeds`; `None`
    /// for an unknown name. The paper's takes no speeds.
    pub fn named(name: &str, speeds: Vec<f64>) -> Option<Self> {
        match name {
            "paper" => Some(Self::Paper),
            "bidirectional" => Some(Self::Bidirectional { speeds }),
            "babble" => Some(Self::Babble { speeds }),
            _ => None,
        }
    }

    /// `paper`, `bidirectional` or `babble`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Bidirectional { .. } => "bidirectional",
            Self::Babble { .. } => "babble",
        }
    }

    fn speeds(&self) -> &[f64] {
        match self {
            Self::Paper => &[1.0],
            Self::Bidirectional { speeds } | Self::Babble { speeds } => speeds,
        }
    }

    /// Checks the speeds, naming the field.
    pub fn check(&self) -> Result<(), CollectError> {
        let speeds = self.speeds();
        let bad = |value: String, expected| {
            Err(CollectError::Param {
                field: "speeds",
                value,
                expected,
            })
        };
        if speeds.is_empty() || speeds.len() > MAX_SPEEDS {
            return bad(
                format!("{} values", speeds.len()),
                "must hold 1 to 16 speeds",
            );
        }
        if let Some(s) = speeds
            .iter()
            .find(|s| !(s.is_finite() && **s >= 0.05 && **s <= 20.0))
        {
            return bad(
                s.to_string(),
                "each speed must be in [0.05, 20] (x 0.628 rad/s)",
            );
        }
        Ok(())
    }

    /// The protocol's duration, s, for the grid and speed of `params`.
    pub fn duration_s(&self, params: &CollectParams) -> f64 {
        let blocks = (params.bend_steps * params.insertions) as f64;
        let sweep = params.sweep_period_s();
        match self {
            Self::Paper | Self::Babble { .. } => blocks * sweep,
            Self::Bidirectional { speeds } => {
                blocks * speeds.iter().map(|s| 2.0 * sweep / s).sum::<f64>()
            }
        }
    }

    /// Samples that keep the paper's sample period (its duration over
    /// 20,000 samples) for this protocol's duration.
    pub fn default_samples(&self, params: &CollectParams) -> usize {
        let paper = CollectParams::default();
        let dt = Self::Paper.duration_s(&paper) / paper.samples as f64;
        (self.duration_s(params) / dt).round().max(1.0) as usize
    }
}

/// A protocol set up for one collection: the command at any time.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    protocol: Protocol,
    duration_s: f64,
    /// Babble: per component (bend y, bend z, stage) its sines' (amplitude,
    /// frequency in Hz, phase).
    sines: [[(f64, f64, f64); BABBLE_TERMS]; 3],
}

impl Plan {
    /// Checks the protocol and draws the babble from the collection's seed.
    pub(crate) fn new(params: &CollectParams) -> Result<Self, CollectError> {
        params.protocol.check()?;
        let mut sines = [[(0.0, 0.0, 0.0); BABBLE_TERMS]; 3];
        if let Protocol::Babble { .. } = params.protocol {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            rng.set_stream(BABBLE_STREAM);
            let base_hz = 1.0 / params.sweep_period_s();
            for component in &mut sines {
                let weights: [f64; BABBLE_TERMS] =
                    std::array::from_fn(|_| 0.2 + rng.random::<f64>());
                let total: f64 = weights.iter().sum();
                for (term, w) in component.iter_mut().zip(weights) {
                    let hz = base_hz * (0.5 + 1.5 * rng.random::<f64>());
                    let phase = std::f64::consts::TAU * rng.random::<f64>();
                    *term = (w / total, hz, phase);
                }
            }
        }
        Ok(Self {
            protocol: params.protocol.clone(),
            duration_s: params.protocol.duration_s(params),
            sines,
        })
    }

    /// The time between samples.
    pub(crate) fn sample_period_s(&self, params: &CollectParams) -> f64 {
        match self.protocol {
            // Bit for bit the paper's figure.
            Protocol::Paper => params.sample_period_s(),
            _ => self.duration_s / params.samples as f64,
        }
    }

    /// The part of a planned protocol that time `t_s` falls in: the
    /// commands jump only where it changes (the bidirectional protocol's grid
    /// steps); the babble is one smooth part.
    pub(crate) fn block(&self, params: &CollectParams, t_s: f64) -> usize {
        match &self.protocol {
            Protocol::Paper | Protocol::Babble { .. } => 0,
            Protocol::Bidirectional { speeds } => {
                let sweep = params.sweep_period_s();
                let block_s: f64 = speeds.iter().map(|s| 2.0 * sweep / s).sum();
                let last = params.bend_steps * params.insertions - 1;
                ((t_s / block_s) as usize).min(last)
            }
        }
    }

    /// The command at time `t_s`; `None` for the paper's protocol, whose
    /// commands `collect` computes itself.
    pub(crate) fn command(
        &self,
        model: &RobotModel,
        params: &CollectParams,
        t_s: f64,
    ) -> Option<ServoCommand> {
        let (ins_lo, ins_hi) = model.insertion_range_mm();
        let insertion_at = |ins_i: usize| {
            if params.insertions == 1 {
                0.5 * (ins_lo + ins_hi)
            } else {
                ins_lo + (ins_hi - ins_lo) * ins_i as f64 / (params.insertions - 1) as f64
            }
        };
        match &self.protocol {
            Protocol::Paper => None,
            Protocol::Bidirectional { speeds } => {
                let sweep = params.sweep_period_s();
                let block_s: f64 = speeds.iter().map(|s| 2.0 * sweep / s).sum();
                let last = params.bend_steps * params.insertions - 1;
                let block = ((t_s / block_s) as usize).min(last);
                let (ins_i, bend_i) = (block / params.bend_steps, block % params.bend_steps);
                let theta = -params.max_bend_rad
                    + 2.0 * params.max_bend_rad * bend_i as f64 / (params.bend_steps - 1) as f64;
                // Which speed's pass, and how far into it.
                let mut tau = t_s - block as f64 * block_s;
                let mut phi = 0.0;
                for (i, s) in speeds.iter().enumerate() {
                    let one_way = sweep / s;
                    if tau < 2.0 * one_way || i + 1 == speeds.len() {
                        let rate = params.phi_rate_rad_per_s * s;
                        phi = if tau < one_way {
                            rate * tau
                        } else {
                            (std::f64::consts::TAU - rate * (tau - one_way)).max(0.0)
                        };
                        break;
                    }
                    tau -= 2.0 * one_way;
                }
                Some(cc::command_for(model, theta, phi, insertion_at(ins_i)))
            }
            Protocol::Babble { speeds } => {
                // Excitation time: each part runs `speed` times faster.
                let part_s = self.duration_s / speeds.len() as f64;
                let part = ((t_s / part_s) as usize).min(speeds.len() - 1);
                let w = speeds[..part].iter().sum::<f64>() * part_s
                    + (t_s - part as f64 * part_s) * speeds[part];
                let value = |c: usize| {
                    self.sines[c]
                        .iter()
                        .map(|(a, hz, ph)| a * (std::f64::consts::TAU * hz * w + ph).sin())
                        .sum::<f64>()
                };
                let (mut by, mut bz) = (
                    params.max_bend_rad * value(0),
                    params.max_bend_rad * value(1),
                );
                let bend = by.hypot(bz);
                if bend > params.max_bend_rad {
                    let s = params.max_bend_rad / bend;
                    by *= s;
                    bz *= s;
                }
                let insertion = 0.5 * (ins_lo + ins_hi) + 0.5 * (ins_hi - ins_lo) * value(2);
                Some(cc::command_for(
                    model,
                    by.hypot(bz),
                    bz.atan2(by),
                    insertion,
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotParams;

    fn params(protocol: Protocol) -> CollectParams {
        CollectParams {
            protocol,
            ..CollectParams::default()
        }
    }

    #[test]
    fn bidirectional_turns_back_and_repeats_at_each_speed() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let p = params(Protocol::Bidirectional {
            speeds: vec![1.0, 2.0],
        });
        let plan = Plan::new(&p).unwrap();
        let sweep = p.sweep_period_s();
        // One (bend, stage) block: 2 sweeps at speed 1, 2 at speed 2.
        assert!((p.protocol.duration_s(&p) - 65.0 * 3.0 * sweep).abs() < 1e-9);
        let c = |t: f64| plan.command(&model, &p, t).unwrap();
        // Forward a quarter turn, then back at the same point: same command.
        let fwd = c(0.25 * sweep);
        let back = c(1.75 * sweep);
        assert!(
            (fwd.right_deg - back.right_deg).abs() < 1e-9,
            "{fwd:?} {back:?}"
        );
        assert!((fwd.left_deg - back.left_deg).abs() < 1e-9);
        // The fast pass reaches the quarter turn in half the time.
        let fast = c(2.0 * sweep + 0.125 * sweep);
        assert!((fast.right_deg - fwd.right_deg).abs() < 1e-9);
        assert!((fast.left_deg - fwd.left_deg).abs() < 1e-9);
        // The paper's protocol leaves the commands to collect.
        let paper = params(Protocol::Paper);
        assert!(
            Plan::new(&paper)
                .unwrap()
                .command(&model, &paper, 1.0)
                .is_none()
        );
    }

    #[test]
    fn babble_is_seeded_smooth_bounded_and_reverses() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let p = params(Protocol::Babble {
            speeds: vec![1.0, 2.0],
        });
        let a = Plan::new(&p).unwrap();
        let b = Plan::new(&p).unwrap();
        let other = Plan::new(&CollectParams {
            seed: 9,
            ..p.clone()
        })
        .unwrap();
        let dt = a.sample_period_s(&p);
        let (mut reversals, mut last_d, mut max_step) = (0, 0.0, 0.0f64);
        let mut prev = a.command(&model, &p, 0.0).unwrap();
        let limit = cc::command_for(&model, p.max_bend_rad, 0.0, 0.0).right_deg;
        let mut differs = false;
        for k in 1..p.samples {
            let t = k as f64 * dt;
            let c = a.command(&model, &p, t).unwrap();
            assert_eq!(c, b.command(&model, &p, t).unwrap());
            differs |= c != other.command(&model, &p, t).unwrap();
            assert!(c.right_deg.hypot(c.left_deg) <= limit * (1.0 + 1e-9));
            let d = c.right_deg - prev.right_deg;
            max_step = max_step.max(d.abs());
            if d * last_d < 0.0 {
                reversals += 1;
            }
            last_d = d;
            prev = c;
        }
        assert!(differs, "another seed gives another excitation");
        assert!(reversals > 50, "{reversals} reversals");
        // Smooth: no sample jumps more than a small part of the range.
        assert!(max_step < 0.05 * limit, "{max_step} of {limit}");
        assert!(p.protocol.default_samples(&p) == 20_000);
    }

    #[test]
    fn bad_speeds_are_refused_by_field() {
        for speeds in [vec![], vec![0.0], vec![f64::NAN], vec![1.0; 17]] {
            let e = Plan::new(&params(Protocol::Babble { speeds })).unwrap_err();
            assert!(e.to_string().contains("speeds"), "{e}");
        }
    }
}
