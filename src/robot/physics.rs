//! One quasi-static step of the virtual TSM (docs/ROBOT.md gives every equation).
//!
//! Unknowns: the four servo-end tendon tensions `T_i`. For given `T`, a single
//! pass from base to tip gives the tension at each joint (capstan friction), the
//! bend of each joint (tube stiffness against the tendon moments), and the tendon
//! path lengths; the residual is each tendon's elastic elongation minus the
//! stretch its geometry imposes. Newton with an exact Jacobian (forward-mode
//! dual numbers over the four tensions) and a backtracking line search solves
//! it, warm-started from the previous step.

use std::ops::Sub;

use super::dual::D;
use super::errors::{SimError, StateSnapshot};
use super::gravity::{self, GRAVITY_BEND_TOLERANCE_RAD, MAX_GRAVITY_PASSES};
use super::model::{RobotModel, TENDON_DIR};
use super::servo;
use super::solver::{Failure, Loading, Settings, solve};
use super::state::RobotState;

/// Servo and stage command: the servo angles in degrees (positive
/// right bends toward +y, positive left toward +z) and the stage position.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ServoCommand {
    pub right_deg: f64,
    pub left_deg: f64,
    pub insertion_mm: f64,
}

/// What one step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutput {
    /// The tip as it is.
    pub tip_true_mm: [f64; 3],
    /// The tip as the EM tracker reports it.
    pub tip_measured_mm: [f64; 3],
    /// True when the command exceeded the servo or stage travel and was clamped.
    pub clamped: bool,
    /// The command after clamping: what the actuators received.
    pub applied: ServoCommand,
    /// Servo-end tension of the tendons at 0, 90, 180, 270 degrees, N (>= 0 with slack on).
    pub tension_n: [f64; 4],
    /// Tension of each tendon at the last joint, N.
    pub tip_tension_n: [f64; 4],
    /// Sum of the joint bends `[toward +y, toward +z]`, rad.
    pub total_bend_rad: [f64; 2],
    /// Newton iterations this step needed (over every gravity pass).
    pub iterations: usize,
    /// The servo encoders' readings `[right, left]`, deg (the command after
    /// quantisation and the gear play, with the encoder's noise and resolution).
    pub encoder_deg: [f64; 2],
    /// Where the constraint tube's end is, mm into the section.
    pub tube_mm: f64,
    /// Length each tendon has gained by creep and wear so far, mm.
    pub creep_mm: [f64; 4],
}

/// What the residual needs besides the loading: per-tendon friction and
/// pre-stretch, and per joint the tube, gravity and the last shape.
struct Ctx<'a> {
    mu: [f64; 4],
    e0_mm: [f64; 4],
    free: &'a [f64],
    gravity_nmm: &'a [[f64; 2]],
    prev_bend: &'a [[f64; 2]],
}

/// Wrap angles below this are smoothed (`sqrt(q + eps^2) - eps`) so the
/// Jacobian exists at the straight pose.
const WRAP_SMOOTHING_RAD: f64 = 1e-3;

/// `cos(b/2) - 1` and `sin(b/2) / b` as functions of `q = b^2`, each with
/// its derivative in `q`: `((cos_half_m1, d/dq), (sinc_half, d/dq))`. One
/// `sin_cos(b/4)` gives both (`sin(b/2) = 2 s c`, `cos(b/2) - 1 = -2 s^2`).
fn half_angle_terms(q: f64) -> ((f64, f64), (f64, f64)) {
    if q < 1e-4 {
        (
            (
                -q / 8.0 + q * q / 384.0 - q * q * q / 46080.0,
                -1.0 / 8.0 + q / 192.0 - q * q / 15360.0,
            ),
            (
                0.5 - q / 48.0 + q * q / 3840.0 - q * q * q / 645120.0,
                -1.0 / 48.0 + q / 1920.0 - q * q / 215040.0,
            ),
        )
    } else {
        let b = q.sqrt();
        let (s4, c4) = (b / 4.0).sin_cos();
        let s = 2.0 * s4 * c4;
        let c = 1.0 - 2.0 * s4 * s4;
        let dg_db = c / (2.0 * b) - s / (b * b);
        ((c - 1.0, -s / (4.0 * b)), (s / b, dg_db / (2.0 * b)))
    }
}

/// Residual `F_i` (mm) and Jacobian `dF_i/dT_j` at tensions `t`; writes the joint
/// bends into `bend` and the tip-joint tensions into `tip_t`.
fn residual(
    model: &RobotModel,
    ctx: &Ctx,
    load: &Loading,
    t: &[f64; 4],
    bend: &mut [[f64; 2]],
    tip_t: &mut [f64; 4],
) -> ([f64; 4], [[f64; 4]; 4]) {
    let (pull_mm, dir) = (&load.pull_mm, &load.dir);
    let p = model.params();
    let fx = p.effects;
    let r = p.tendon_guide_radius_mm;
    let h = p.joint_pitch_mm / 2.0;
    let kj = p.joint_stiffness_nmm_per_rad;
    let arm = r / kj;
    let mu = &ctx.mu;
    let c_seg = model.segment_compliance_mm_per_n();
    let coupling = if fx.joint_coupling {
        p.joints.coupling
    } else {
        0.0
    };
    let band_per_n = p.joints.surface_friction_coefficient * p.joints.contact_radius_mm / kj;
    let tt: [D; 4] = std::array::from_fn(|i| D::var(t[i], i));
    let mut ratio: [D; 4] = std::array::from_fn(|i| {
        if fx.friction {
            D::c((-mu[i] * dir[i] * p.entry_wrap_rad).exp())
        } else {
            D::c(1.0)
        }
    });
    let mut comp = [D::c(model.free_compliance_mm_per_n()); 4];
    let mut dl = [D::c(0.0); 4];
    let mut baseward = [D::c(0.0); 2];
    for (k, bk) in bend.iter_mut().enumerate() {
        let tk: [D; 4] = std::array::from_fn(|i| tt[i] * ratio[i]);
        let mut by = D::c(0.0);
        let mut bz = D::c(0.0);
        for i in 0..4 {
            by = by + tk[i].scale(arm * TENDON_DIR[i][0]);
            bz = bz + tk[i].scale(arm * TENDON_DIR[i][1]);
        }
        if fx.gravity {
            by = by + D::c(ctx.gravity_nmm[k][0] / kj);
            bz = bz + D::c(ctx.gravity_nmm[k][1] / kj);
        }
        let free = ctx.free[k];
        // Elastic equilibrium bend, with the baseward joint's drag (coupling)
        // and the tube holding the covered part of the joint straight.
        by = (by.scale(1.0 - coupling) + baseward[0].scale(coupling)).scale(free);
        bz = (bz.scale(1.0 - coupling) + baseward[1].scale(coupling)).scale(free);
        if fx.joint_friction && free > 0.0 && band_per_n > 0.0 {
            [by, bz] = joint_play(
                [by, bz],
                ctx.prev_bend[k],
                (tk[0] + tk[1] + tk[2] + tk[3]).scale(band_per_n * free),
            );
        }
        baseward = [by, bz];
        *bk = [by.v, bz.v];
        let q = by * by + bz * bz;
        let (chm1, sh) = if fx.exact_tendon_path {
            let ((a, da), (b, db)) = half_angle_terms(q.v);
            (q.chain(a, da), q.chain(b, db))
        } else {
            (D::c(0.0), D::c(0.5))
        };
        for i in 0..4 {
            let proj = by.scale(TENDON_DIR[i][0]) + bz.scale(TENDON_DIR[i][1]);
            // Chord between the guide holes minus its straight length 2h:
            // 2h (cos(b/2) - 1) - 2 r (b . rho_i) sin(b/2) / b; first order -r (b . rho_i).
            dl[i] = dl[i] + chm1.scale(2.0 * h) - (proj * sh).scale(2.0 * r);
            comp[i] = comp[i] + ratio[i].scale(c_seg);
        }
        if fx.friction {
            let w = q
                .chain(
                    (q.v + WRAP_SMOOTHING_RAD * WRAP_SMOOTHING_RAD).sqrt(),
                    0.5 / (q.v + WRAP_SMOOTHING_RAD * WRAP_SMOOTHING_RAD).sqrt(),
                )
                .sub(D::c(WRAP_SMOOTHING_RAD));
            for i in 0..4 {
                ratio[i] = ratio[i] * w.scale(-mu[i] * dir[i]).exp();
            }
        }
        for i in 0..4 {
            tip_t[i] = tk[i].v;
        }
    }
    let mut f = [0.0; 4];
    let mut jac = [[0.0; 4]; 4];
    for i in 0..4 {
        let g = dl[i] + D::c(pull_mm[i] + ctx.e0_mm[i]);
        let stretch_gap = comp[i] * tt[i] - g;
        let fi = if fx.slack {
            // Slack is the complementarity T >= 0, C T - g >= 0, T (C T - g) = 0
            // (taut: C T = g; slack: T = 0 and g <= 0), solved through the
            // Fischer-Burmeister function. Scaling T by 1 mm/N keeps a taut
            // rigid tendon away from the degenerate corner a = b = 0.
            fischer_burmeister(tt[i].scale(FB_SCALE_MM_PER_N), stretch_gap)
        } else {
            stretch_gap
        };
        f[i] = fi.v;
        jac[i] = fi.d;
    }
    (f, jac)
}

/// The joint-surface friction's play: a joint stays at its previous bend
/// `prev` while the elastic bend `el` lies within `band` (rad) of it, else it
/// is dragged to the edge of the disc of radius `band` around `el`.
fn joint_play(el: [D; 2], prev: [f64; 2], band: D) -> [D; 2] {
    let dy = D::c(prev[0]) - el[0];
    let dz = D::c(prev[1]) - el[1];
    let n2 = dy * dy + dz * dz;
    if n2.v.sqrt() <= band.v {
        return [D::c(prev[0]), D::c(prev[1])];
    }
    let n = n2.v.sqrt();
    // band / |d| as a dual: d(1/n) = -dn / n^2, dn = d(n2) / (2 n).
    let inv_n = n2.chain(1.0 / n, -0.5 / (n * n * n));
    let s = band * inv_n;
    [el[0] + dy * s, el[1] + dz * s]
}

/// Tension scale of the slack complementarity, mm/N.
const FB_SCALE_MM_PER_N: f64 = 1.0;

/// `a + b - sqrt(a^2 + b^2)`: zero exactly when `a >= 0, b >= 0, a b = 0`.
fn fischer_burmeister(a: D, b: D) -> D {
    let r = (a.v * a.v + b.v * b.v).sqrt();
    let (da, db) = if r > 1e-300 {
        (1.0 - a.v / r, 1.0 - b.v / r)
    } else {
        (
            1.0 - std::f64::consts::FRAC_1_SQRT_2,
            1.0 - std::f64::consts::FRAC_1_SQRT_2,
        )
    };
    let mut d = [0.0; 4];
    for (k, dk) in d.iter_mut().enumerate() {
        *dk = da * a.d[k] + db * b.d[k];
    }
    D {
        v: a.v + b.v - r,
        d,
    }
}

/// Tip position from the joint bends: `tip = base + sum_k R_1..R_k (pitch, 0, 0)`,
/// each `R_k` the rotation by `|b_k|` bending the axis toward `b_k`.
/// Writes each joint's origin and frame (before it bends) into `origin`, `frame`.
fn tip_from_bends(
    bend: &[[f64; 2]],
    pitch_mm: f64,
    base_x_mm: f64,
    origin: &mut [[f64; 3]],
    frame: &mut [[[f64; 3]; 3]],
) -> [f64; 3] {
    let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut pos = [base_x_mm, 0.0, 0.0];
    for ((&[by, bz], o), f) in bend.iter().zip(origin.iter_mut()).zip(frame.iter_mut()) {
        *o = pos;
        *f = r;
        let q = by * by + bz * bz;
        // sin(b)/b and (1 - cos b)/b^2, by series near the straight pose.
        let (s1, s2) = if q < 1e-8 {
            (1.0 - q / 6.0, 0.5 - q / 24.0)
        } else {
            let b = q.sqrt();
            (b.sin() / b, (1.0 - b.cos()) / q)
        };
        // Unnormalised axis (0, -bz, by); K its cross-product matrix.
        let k = [[0.0, -by, -bz], [by, 0.0, 0.0], [bz, 0.0, 0.0]];
        let mut k2 = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                k2[i][j] = (0..3).map(|m| k[i][m] * k[m][j]).sum();
            }
        }
        let mut rot = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rot[i][j] = f64::from(u8::from(i == j)) + s1 * k[i][j] + s2 * k2[i][j];
            }
        }
        let mut next = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                next[i][j] = (0..3).map(|m| r[i][m] * rot[m][j]).sum();
            }
        }
        r = next;
        for (p, row) in pos.iter_mut().zip(&r) {
            *p += pitch_mm * row[0];
        }
    }
    pos
}

/// The longest step the robot takes, s: a step settles the joints once
/// and integrates lag, creep and friction wander over it, which holds for
/// the tens of milliseconds of a control loop, still for an hour's wait, not
/// for ages (a step of 1e200 s crept every tendon past the section's length).
pub const MAX_DT_S: f64 = 3600.0;

/// Advances the robot by `dt_s` seconds under `cmd` and returns the tip. Allocates nothing.
///
/// Commands beyond the servo or stage travel are clamped (and flagged) before
/// they reach the physics. A step whose equilibrium does not converge returns
/// [`SimError::NonConvergence`] with the step index and the state; the actuator,
/// friction and tension history is then left as it was before the step (only the
/// per-joint scratch holds the last iterate).
pub fn step(
    model: &RobotModel,
    state: &mut RobotState,
    cmd: ServoCommand,
    dt_s: f64,
) -> Result<StepOutput, SimError> {
    let p = model.params();
    let fx = p.effects;
    let step_no = state.step;
    if !(dt_s > 0.0 && dt_s <= MAX_DT_S) {
        return Err(SimError::BadTimeStep {
            step: step_no,
            dt_s,
        });
    }
    for (field, value) in [
        ("right_deg", cmd.right_deg),
        ("left_deg", cmd.left_deg),
        ("insertion_mm", cmd.insertion_mm),
    ] {
        if !value.is_finite() {
            return Err(SimError::NonFiniteCommand {
                step: step_no,
                field,
                value,
            });
        }
    }
    let travel = p.servo_travel_deg;
    let applied = ServoCommand {
        right_deg: cmd.right_deg.clamp(-travel, travel),
        left_deg: cmd.left_deg.clamp(-travel, travel),
        insertion_mm: cmd
            .insertion_mm
            .clamp(p.insertion_min_mm, p.insertion_max_mm),
    };
    let clamped = applied != cmd;

    let mut servo_out = [applied.right_deg, applied.left_deg];
    if fx.servo_quantisation {
        let q = p.servo.resolution_deg;
        servo_out = servo_out.map(|a| servo::quantise(a, q).clamp(-travel, travel));
    }
    if fx.backlash {
        let half = p.backlash_deg / 2.0;
        for (out, prev) in servo_out.iter_mut().zip(state.servo_out_deg) {
            *out = play(prev, *out, half);
        }
    }
    let rp = model.pulley_mm_per_rad();
    let u_r = rp * servo_out[0].to_radians();
    let u_l = rp * servo_out[1].to_radians();
    let target = [u_r, u_l, -u_r, -u_l];
    let mut pull = target;
    if fx.lag && p.lag_time_constant_s > 0.0 {
        let a = 1.0 - (-dt_s / p.lag_time_constant_s).exp();
        for (u, (old, tgt)) in pull.iter_mut().zip(state.pull_mm.iter().zip(target)) {
            *u = old + a * (tgt - old);
        }
    }
    let slide: [f64; 4] = std::array::from_fn(|i| pull[i] - state.pull_mm[i]);
    let mut dir = state.friction_dir;
    for i in 0..4 {
        dir[i] = (dir[i] + slide[i] / p.friction_presliding_mm).clamp(-1.0, 1.0);
    }
    // The robot's own noise is drawn from a copy so that a failed step
    // leaves the state as it was.
    let mut rng = state.rng.clone();
    let mut stick = state.stick;
    let mut fvar = state.friction_var;
    let mut mu = [p.friction_coefficient; 4];
    for i in 0..4 {
        if fx.stick_slip {
            stick[i] = p.stick_slip.advance(stick[i], slide[i], dt_s);
            mu[i] *= p.stick_slip.factor(stick[i]);
        }
        if fx.friction_variation {
            fvar[i] = p.friction_variation.advance(fvar[i], dt_s, &mut rng);
            mu[i] *= 1.0 + fvar[i];
        }
    }

    let target = Loading { pull_mm: pull, dir };
    let previous = Loading {
        pull_mm: state.pull_mm,
        dir: state.friction_dir,
    };
    let settings = Settings {
        tolerance_mm: p.solver_tolerance_mm,
        max_iterations: p.solver_max_iterations,
        non_negative: fx.slack,
    };
    let straight = model.straight_tension_n(&state.creep_mm);
    let e0_mm = model.rest_stretch_per_tendon_mm(&state.creep_mm);
    let base_x = p.base_x_at_zero_insertion_mm + applied.insertion_mm;
    let mut tip_t = [0.0; 4];
    let mut warm = (previous, state.tension_n);
    let mut iterations = 0;
    let mut t;
    let mut tip_true_mm;
    let passes = if fx.gravity { MAX_GRAVITY_PASSES } else { 1 };
    if fx.gravity {
        // The torques move smoothly with the commands: extrapolating the last
        // two steps' starts the fixed point closer than the last step's
        // torques alone, and saves tendon solves (the end point is the same
        // fixed point, to its tolerance).
        gravity::extrapolate(&mut state.gravity_nmm, &mut state.gravity_prev_nmm);
    }
    let mut pass = 0;
    loop {
        let ctx = Ctx {
            mu,
            e0_mm,
            free: &state.free,
            gravity_nmm: &state.gravity_nmm,
            prev_bend: &state.bend_prev,
        };
        let bend = &mut state.bend_rad;
        let mut res =
            |load: &Loading, tn: &[f64; 4]| residual(model, &ctx, load, tn, bend, &mut tip_t);
        let solved = solve(&mut res, &target, (&warm.0, warm.1), straight, &settings);
        (t, iterations) = match solved {
            Ok((tn, it)) => (tn, iterations + it),
            Err(fail) => return Err(non_convergence(model, state, step_no, cmd, fail, pull)),
        };
        tip_true_mm = tip_from_bends(
            &state.bend_rad,
            p.joint_pitch_mm,
            base_x,
            &mut state.origin_mm,
            &mut state.frame,
        );
        pass += 1;
        if !fx.gravity {
            break;
        }
        let change = gravity::torques(
            &p.gravity,
            &state.origin_mm,
            &state.frame,
            tip_true_mm,
            &mut state.gravity_nmm,
        );
        if change / p.joint_stiffness_nmm_per_rad < GRAVITY_BEND_TOLERANCE_RAD || pass >= passes {
            break;
        }
        warm = (target, t);
    }

    if !(tip_true_mm.iter().all(|v| v.is_finite()) && t.iter().all(|v| v.is_finite())) {
        let fail = Failure {
            iterations,
            residual_mm: f64::INFINITY,
            tension_n: t,
        };
        return Err(non_convergence(model, state, step_no, cmd, fail, pull));
    }
    let distortion = model.distortion_mm(tip_true_mm);
    let seen: [f64; 3] = std::array::from_fn(|a| tip_true_mm[a] + distortion[a]);
    let tip_measured_mm = state.tracker.measure(seen);
    let encoder_deg = servo_out.map(|a| {
        servo::read(
            a,
            &p.servo,
            fx.servo_quantisation,
            fx.encoder_noise,
            &mut rng,
        )
    });
    let mut total = [0.0; 2];
    for b in &state.bend_rad {
        total[0] += b[0];
        total[1] += b[1];
    }
    if fx.tendon_creep {
        for i in 0..4 {
            state.creep_mm[i] += p.tendon_creep.growth_mm(t[i], dt_s, slide[i]);
        }
    }
    state.bend_prev.copy_from_slice(&state.bend_rad);
    state.servo_out_deg = servo_out;
    state.pull_mm = pull;
    state.friction_dir = dir;
    state.stick = stick;
    state.friction_var = fvar;
    state.rng = rng;
    state.tension_n = t;
    state.encoder_deg = encoder_deg;
    state.elapsed_s += dt_s;
    state.step += 1;
    Ok(StepOutput {
        tip_true_mm,
        tip_measured_mm,
        clamped,
        applied,
        tension_n: t,
        tip_tension_n: tip_t,
        total_bend_rad: total,
        iterations,
        encoder_deg,
        tube_mm: state.tube_mm,
        creep_mm: state.creep_mm,
    })
}

/// Play operator of half-width `half`: the output follows the input only once
/// the input has taken up the play.
fn play(out: f64, input: f64, half: f64) -> f64 {
    out.clamp(input - half, input + half)
}

fn non_convergence(
    model: &RobotModel,
    state: &RobotState,
    step: u64,
    command: ServoCommand,
    fail: Failure,
    pull_mm: [f64; 4],
) -> SimError {
    SimError::NonConvergence {
        step,
        iterations: fail.iterations,
        residual_mm: fail.residual_mm,
        snapshot: Box::new(StateSnapshot {
            command,
            params: model.params().clone(),
            bend_rad: state.bend_rad.clone(),
            tension_n: fail.tension_n,
            pull_mm,
        }),
    }
}
