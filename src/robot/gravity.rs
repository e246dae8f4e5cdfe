//! Gravity: the weight of the vertebrae (with their share of the silicone
//! tube) and of the tracker sensor at the tip, in the joint equilibrium.
//!
//! The weight's moment about joint `k` depends on the shape of the whole
//! chain beyond it, so it cannot enter the single base-to-tip pass of the
//! tendon residual. [`super::step`] solves the tendon equilibrium with the
//! gravity torques held fixed, recomputes them on the new shape and solves
//! again until the joint bends they cause change by less than
//! [`GRAVITY_BEND_TOLERANCE_RAD`] (a contraction: the torques change with the
//! shape far less than the joints' stiffness resists). A step's first pass
//! starts from the torques extrapolated from the last two steps
//! ([`extrapolate`]), which are closer to the new fixed point than the last
//! step's alone while the commands move smoothly.

use serde::{Deserialize, Serialize};

use super::errors::RobotError;

/// Standard gravity, in N per gram (9.80665 m/s^2).
pub const STANDARD_GRAVITY_N_PER_G: f64 = 9.80665e-3;

/// Passes of the gravity fixed point stop when no joint's gravity bend
/// changes by more than this.
pub const GRAVITY_BEND_TOLERANCE_RAD: f64 = 1e-7;

/// The most tendon solves one step spends on the gravity fixed point.
pub const MAX_GRAVITY_PASSES: usize = 6;

/// `[gravity]`: masses and the direction of gravity in the robot's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravityParams {
    /// Unit-free direction of gravity in the robot frame (x along the robot
    /// axis); normalised. Default `[0, 0, -1]`: the robot horizontal, the
    /// left servo's plane vertical.
    pub direction: [f64; 3],
    /// Mass of one vertebra with its share of the silicone tube, g, at the
    /// middle of its link.
    pub joint_mass_g: f64,
    /// Mass at the tip (the EM sensor, its cable's share, the end cap), g.
    pub tip_mass_g: f64,
}

impl Default for GravityParams {
    fn default() -> Self {
        Self {
            direction: [0.0, 0.0, -1.0],
            joint_mass_g: 0.1,
            tip_mass_g: 0.5,
        }
    }
}

impl GravityParams {
    pub(crate) fn check(&self) -> Result<(), RobotError> {
        let n = self.direction.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9 && n < 1e6) {
            return Err(RobotError::InvalidField {
                field: "gravity.direction",
                value: format!("{:?}", self.direction),
                allowed: "a finite, non-zero 3-vector (normalised)".into(),
            });
        }
        for (field, v) in [
            ("gravity.joint_mass_g", self.joint_mass_g),
            ("gravity.tip_mass_g", self.tip_mass_g),
        ] {
            if !(v.is_finite() && (0.0..=1000.0).contains(&v)) {
                return Err(RobotError::InvalidField {
                    field,
                    value: v.to_string(),
                    allowed: "0 ..= 1000 g".into(),
                });
            }
        }
        Ok(())
    }

    /// Weight vectors in N: of one vertebra and of the tip mass.
    pub(crate) fn weights_n(&self) -> ([f64; 3], [f64; 3]) {
        let n = self.direction.iter().map(|v| v * v).sum::<f64>().sqrt();
        let unit = self.direction.map(|v| v / n);
        (
            unit.map(|u| u * self.joint_mass_g * STANDARD_GRAVITY_N_PER_G),
            unit.map(|u| u * self.tip_mass_g * STANDARD_GRAVITY_N_PER_G),
        )
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Generalised gravity torque on each joint's bend coordinates `[b_y, b_z]`,
/// N mm, from the joint origins `origin[k]` and the frames `frame[k]` (the
/// orientation before joint `k` bends, columns the local axes) of the shape;
/// `tip` the end of the last link. Returns the largest change of a torque
/// component from what `out` held, N mm.
///
/// The moment about joint `k` is `sum_{j >= k} (c_j - o_k) x W + (tip - o_k) x W_tip`
/// (`c_j` the middle of link `j`); a bend `b_y` rotates about the local z axis and
/// `b_z` about the local -y axis, so the torques are `M_local . (0, 0, 1)` and
/// `M_local . (0, -1, 0)`.
pub(crate) fn torques(
    params: &GravityParams,
    origin: &[[f64; 3]],
    frame: &[[[f64; 3]; 3]],
    tip: [f64; 3],
    out: &mut [[f64; 2]],
) -> f64 {
    let mut change: f64 = 0.0;
    let (w, w_tip) = params.weights_n();
    // Tip to base: the distal weight and its first moment.
    // Vertebrae beyond joint k (their weights are equal) and their centres' sum.
    let mut mass_n = 0.0;
    let n = origin.len();
    // Link k runs from origin[k] to origin[k + 1] (the tip for the last).
    let mut sum_c = [0.0; 3];
    for k in (0..n).rev() {
        let end = if k + 1 < n { origin[k + 1] } else { tip };
        for a in 0..3 {
            sum_c[a] += 0.5 * (origin[k][a] + end[a]);
        }
        mass_n += 1.0;
        let o = origin[k];
        let lever_joint = [
            sum_c[0] - mass_n * o[0],
            sum_c[1] - mass_n * o[1],
            sum_c[2] - mass_n * o[2],
        ];
        let lever_tip = [tip[0] - o[0], tip[1] - o[1], tip[2] - o[2]];
        let m1 = cross(lever_joint, w);
        let m2 = cross(lever_tip, w_tip);
        let m = [m1[0] + m2[0], m1[1] + m2[1], m1[2] + m2[2]];
        // Local components: M_local = F^T M (columns of F are the local axes).
        let f = &frame[k];
        let local_y = f[0][1] * m[0] + f[1][1] * m[1] + f[2][1] * m[2];
        let local_z = f[0][2] * m[0] + f[1][2] * m[1] + f[2][2] * m[2];
        let new = [local_z, -local_y];
        change = change
            .max((new[0] - out[k][0]).abs())
            .max((new[1] - out[k][1]).abs());
        out[k] = new;
    }
    change
}

/// Moves `current` (the last step's converged torques) to the linear
/// extrapolation `2 current - previous` and keeps the old `current` in
/// `previous`, for the next step's first gravity pass.
pub(crate) fn extrapolate(current: &mut [[f64; 2]], previous: &mut [[f64; 2]]) {
    for (c, p) in current.iter_mut().zip(previous.iter_mut()) {
        let last = *c;
        *c = [2.0 * last[0] - p[0], 2.0 * last[1] - p[1]];
        *p = last;
    }
}

#[cfg(test)]
mod tests {
    use crate::robot::{RobotModel, RobotParams, RobotState, ServoCommand, step};

    /// The extrapolated first guess only starts the fixed point: along a
    /// circle of commands, a robot whose every step starts from the last
    /// step's torques alone (no extrapolation) ends each step on the same
    /// shape, to the fixed point's tolerance.
    #[test]
    fn the_extrapolated_start_ends_on_the_same_fixed_point() {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        let mut extrapolated = RobotState::new(&model, 3);
        let mut plain = RobotState::new(&model, 3);
        let mut worst_mm: f64 = 0.0;
        let mut sag_mm: f64 = 0.0;
        for k in 0..400 {
            let phi = f64::from(k) * 0.02;
            let cmd = ServoCommand {
                right_deg: 40.0 * phi.cos(),
                left_deg: 40.0 * phi.sin(),
                insertion_mm: 20.0,
            };
            // `2 g - g = g`: the plain robot's extrapolation is the identity.
            plain.gravity_prev_nmm.copy_from_slice(&plain.gravity_nmm);
            let a = step(&model, &mut extrapolated, cmd, 0.0325).unwrap();
            let b = step(&model, &mut plain, cmd, 0.0325).unwrap();
            let d = (0..3)
                .map(|i| (a.tip_true_mm[i] - b.tip_true_mm[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            worst_mm = worst_mm.max(d);
            sag_mm = sag_mm.max(a.tip_true_mm[2].abs());
        }
        assert!(worst_mm < 1e-4, "tips differ by {worst_mm} mm");
        // Gravity acted (the comparison is not between two straight robots).
        assert!(sag_mm > 1.0, "{sag_mm}");
    }
}
