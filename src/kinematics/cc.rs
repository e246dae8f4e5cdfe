//! Constant-curvature forward and inverse kinematics of the discrete chain.
//!
//! Servo angle to tendon pull: `d = r_p * angle`. A pull `d_r` on the right
//! pair and `d_l` on the left pair bend the section (rigid tendons, equal joint
//! angles) by the total bend vector `(d_r, d_l) / r_g`, so
//! `theta = |(d_r, d_l)| / r_g`, `phi = atan2(d_l, d_r)`. With `beta = theta / N`
//! and pitch `p`, the tip relative to the base is
//! `x = p * sum_{k=1..N} cos(k beta) = p * S * cos((N+1) beta / 2)`,
//! `rho = p * sum_{k=1..N} sin(k beta) = p * S * sin((N+1) beta / 2)`,
//! `S = sin(N beta / 2) / sin(beta / 2)`, and `(y, z) = rho * (cos phi, sin phi)`.

use crate::learn::{Novelty, Regressor};
use crate::robot::{RobotModel, ServoCommand};

/// The inverse uses bends up to this: below the peak of the lateral reach
/// (about 2.33 rad for a long chain), where `rho(theta)` is increasing and the
/// inverse unique.
pub const MAX_BEND_RAD: f64 = 2.0;

/// A CC inverse solution: configuration and the command that produces it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CcSolution {
    /// Total bend `theta >= 0`, rad.
    pub bend_rad: f64,
    /// Bending direction `phi` in `(-pi, pi]`, rad, measured from +y toward +z.
    pub direction_rad: f64,
    pub command: ServoCommand,
    /// True when the target was out of reach and was projected (see [`inverse_projected`]).
    pub projected: bool,
}

/// Why a CC inverse failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CcError {
    #[error("target {axis} = {value} mm is not a finite number")]
    NonFinite { axis: &'static str, value: f64 },
    #[error("target ({:.3}, {:.3}, {:.3}) mm is out of reach: {reason}", target_mm[0], target_mm[1], target_mm[2])]
    Unreachable { target_mm: [f64; 3], reason: String },
}

/// `sin(N b / 2) / sin(b / 2)`, with its limit `N` at the straight pose.
fn chain_factor(n: f64, beta: f64) -> f64 {
    if beta.abs() < 1e-6 {
        n * (1.0 - (n * n - 1.0) * beta * beta / 24.0)
    } else {
        (n * beta / 2.0).sin() / (beta / 2.0).sin()
    }
}

/// Axial and lateral tip offset from the base for a total bend `theta`, mm.
pub fn arc_offsets_mm(model: &RobotModel, bend_rad: f64) -> (f64, f64) {
    let p = model.params();
    let n = p.n_joints as f64;
    let beta = bend_rad / n;
    let s = p.joint_pitch_mm * chain_factor(n, beta);
    let half = (n + 1.0) * beta / 2.0;
    (s * half.cos(), s * half.sin())
}

/// Total bend vector `[toward +y, toward +z]` (rad) the CC model assigns to the servo angles.
pub fn bend_vector_rad(model: &RobotModel, right_deg: f64, left_deg: f64) -> [f64; 2] {
    let p = model.params();
    let k = p.pulley_radius_mm / p.tendon_guide_radius_mm;
    [k * right_deg.to_radians(), k * left_deg.to_radians()]
}

/// Servo command for a configuration: `theta` may be negative (bends toward `phi + pi`).
pub fn command_for(
    model: &RobotModel,
    bend_rad: f64,
    direction_rad: f64,
    insertion_mm: f64,
) -> ServoCommand {
    let p = model.params();
    let k = p.tendon_guide_radius_mm / p.pulley_radius_mm;
    ServoCommand {
        right_deg: (k * bend_rad * direction_rad.cos()).to_degrees(),
        left_deg: (k * bend_rad * direction_rad.sin()).to_degrees(),
        insertion_mm,
    }
}

/// CC forward kinematics: command to tip position, mm. Commands are taken as given
/// (no clamping: the model is a closed form, not the robot).
pub fn forward(model: &RobotModel, cmd: ServoCommand) -> [f64; 3] {
    let [ty, tz] = bend_vector_rad(model, cmd.right_deg, cmd.left_deg);
    let theta = ty.hypot(tz);
    let phi = tz.atan2(ty);
    let (axial, rho) = arc_offsets_mm(model, theta);
    [
        model.params().base_x_at_zero_insertion_mm + cmd.insertion_mm + axial,
        rho * phi.cos(),
        rho * phi.sin(),
    ]
}

/// Largest bend the servo travel allows in direction `phi` (the servo box), capped at [`MAX_BEND_RAD`].
pub fn max_bend_rad(model: &RobotModel, direction_rad: f64) -> f64 {
    let p = model.params();
    let limit = p.pulley_radius_mm * p.servo_travel_deg.to_radians() / p.tendon_guide_radius_mm;
    let (s, c) = direction_rad.sin_cos();
    let mut m = MAX_BEND_RAD;
    if c.abs() > 0.0 {
        m = m.min(limit / c.abs());
    }
    if s.abs() > 0.0 {
        m = m.min(limit / s.abs());
    }
    m
}

/// Bend whose lateral reach is `rho_mm`, by bisection on `[0, cap]` (rho is increasing there).
fn bend_for_reach(model: &RobotModel, rho_mm: f64, cap_rad: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, cap_rad);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if arc_offsets_mm(model, mid).1 < rho_mm {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

fn check_finite(tip_mm: [f64; 3]) -> Result<(), CcError> {
    for (axis, v) in ["x", "y", "z"].into_iter().zip(tip_mm) {
        if !v.is_finite() {
            return Err(CcError::NonFinite { axis, value: v });
        }
    }
    Ok(())
}

/// CC inverse kinematics: tip position to configuration and command. The
/// stage supplies x. A target beyond the servo travel, the bend cap or the
/// stage travel is an [`CcError::Unreachable`].
pub fn inverse(model: &RobotModel, tip_mm: [f64; 3]) -> Result<CcSolution, CcError> {
    let sol = inverse_projected(model, tip_mm)?;
    if sol.projected {
        let reached = forward(model, sol.command);
        return Err(CcError::Unreachable {
            target_mm: tip_mm,
            reason: format!(
                "the nearest pose the servo travel (+-{} deg) and stage ({:?} mm) allow in that direction \
                 puts the tip at ({:.3}, {:.3}, {:.3}) mm",
                model.servo_travel_deg(),
                model.insertion_range_mm(),
                reached[0],
                reached[1],
                reached[2]
            ),
        });
    }
    Ok(sol)
}

/// CC inverse with out-of-reach targets projected onto the reachable boundary:
/// the direction `phi` is kept, the bend is capped at [`max_bend_rad`] (so the
/// lateral reach is the largest possible in that direction), and the insertion
/// is clamped to the stage travel. `projected` says whether that happened.
pub fn inverse_projected(model: &RobotModel, tip_mm: [f64; 3]) -> Result<CcSolution, CcError> {
    check_finite(tip_mm)?;
    let [x, y, z] = tip_mm;
    let rho = y.hypot(z);
    let phi = z.atan2(y);
    let cap = max_bend_rad(model, phi);
    let rho_cap = arc_offsets_mm(model, cap).1;
    let mut projected = false;
    let theta = if rho > rho_cap {
        projected = true;
        cap
    } else {
        bend_for_reach(model, rho, cap)
    };
    let (axial, _) = arc_offsets_mm(model, theta);
    let want = x - model.params().base_x_at_zero_insertion_mm - axial;
    let (lo, hi) = model.insertion_range_mm();
    let insertion = want.clamp(lo, hi);
    projected |= insertion != want;
    Ok(CcSolution {
        bend_rad: theta,
        direction_rad: phi,
        command: command_for(model, theta, phi, insertion),
        projected,
    })
}

/// The CC inverse as a [`Regressor`] from the tip `(x_mm, y_mm, z_mm)` to the
/// servo angles `(right, left)` in degrees, like the learned models (the stage
/// is driven separately). Out-of-reach targets are projected as in
/// [`inverse_projected`]; a non-finite target gives the straight pose `(0, 0)`.
#[derive(Debug, Clone)]
pub struct CcIk {
    model: RobotModel,
}

impl CcIk {
    pub fn new(model: &RobotModel) -> Self {
        Self {
            model: model.clone(),
        }
    }
}

impl Regressor for CcIk {
    fn n_inputs(&self) -> usize {
        3
    }

    fn n_outputs(&self) -> usize {
        2
    }

    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        let tip = [input[0], input[1], input[2]];
        match inverse_projected(&self.model, tip) {
            Ok(sol) => {
                output[0] = sol.command.right_deg;
                output[1] = sol.command.left_deg;
            }
            Err(_) => {
                output[0] = 0.0;
                output[1] = 0.0;
            }
        }
    }

    fn novelty(&self, _input: &[f64]) -> Novelty {
        Novelty::NotApplicable
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotParams;

    fn model() -> RobotModel {
        RobotModel::new(RobotParams::default()).unwrap()
    }

    #[test]
    fn closed_form_equals_the_sum_over_joints() {
        let m = model();
        let p = m.params();
        for theta in [0.0, 1e-9, 1e-4, 0.3, 1.0, 1.57, 2.0] {
            let beta = theta / p.n_joints as f64;
            let (mut ax, mut lat) = (0.0, 0.0);
            for k in 1..=p.n_joints {
                ax += p.joint_pitch_mm * (k as f64 * beta).cos();
                lat += p.joint_pitch_mm * (k as f64 * beta).sin();
            }
            let (a, l) = arc_offsets_mm(&m, theta);
            assert!(
                (a - ax).abs() < 1e-11 && (l - lat).abs() < 1e-11,
                "theta {theta}"
            );
        }
    }

    #[test]
    fn lateral_reach_increases_up_to_the_bend_cap() {
        let m = model();
        let mut prev = -1.0;
        for i in 0..=400 {
            let (_, l) = arc_offsets_mm(&m, MAX_BEND_RAD * i as f64 / 400.0);
            assert!(l > prev);
            prev = l;
        }
    }

    #[test]
    fn fk_of_ik_returns_the_target_across_the_workspace() {
        let m = model();
        for i in 0..40 {
            let phi = i as f64 * 0.37;
            for rho in [0.0, 1e-7, 0.5, 10.0, 30.0, 42.0] {
                for x in [20.0, 45.0, 70.0] {
                    let target = [x, rho * phi.cos(), rho * phi.sin()];
                    let Ok(sol) = inverse(&m, target) else {
                        continue;
                    };
                    let back = forward(&m, sol.command);
                    for a in 0..3 {
                        assert!((back[a] - target[a]).abs() < 1e-9, "{target:?} -> {back:?}");
                    }
                }
            }
        }
        // The paper's circle must be reachable.
        for i in 0..64 {
            let a = i as f64 * std::f64::consts::TAU / 64.0;
            assert!(inverse(&m, [45.0, 30.0 * a.cos(), 30.0 * a.sin()]).is_ok());
        }
    }

    #[test]
    fn unreachable_targets_error_or_project_never_nan() {
        let m = model();
        let e = inverse(&m, [45.0, 0.0, 400.0]).unwrap_err();
        assert!(matches!(e, CcError::Unreachable { .. }), "{e}");
        assert!(inverse(&m, [500.0, 0.0, 0.0]).is_err());
        assert!(matches!(
            inverse(&m, [f64::NAN, 0.0, 0.0]),
            Err(CcError::NonFinite { axis: "x", .. })
        ));
        let s = inverse_projected(&m, [45.0, 0.0, 400.0]).unwrap();
        assert!(s.projected);
        assert!((s.direction_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(s.command.left_deg.abs() <= m.servo_travel_deg() + 1e-9);
        let ik = CcIk::new(&m);
        let mut out = [0.0; 2];
        for q in [
            [45.0, 1e6, -1e6],
            [f64::INFINITY, 0.0, 0.0],
            [0.0, f64::NAN, 1.0],
        ] {
            ik.predict_into(&q, &mut out);
            assert!(out.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn negative_bend_is_the_opposite_direction() {
        let m = model();
        let a = command_for(&m, -0.5, 0.3, 10.0);
        let b = command_for(&m, 0.5, 0.3 + std::f64::consts::PI, 10.0);
        assert!(
            (a.right_deg - b.right_deg).abs() < 1e-12 && (a.left_deg - b.left_deg).abs() < 1e-12
        );
    }
}
