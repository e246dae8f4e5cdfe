//! The globalised Newton solve of the four-tension equilibrium.
//!
//! A plain Newton iteration warm-started from the previous step fails on soft,
//! long or high-friction robots: the capstan factors make the residual strongly
//! nonlinear, a full step can overflow to a non-finite residual, and a line
//! search that accepts any small step eventually accepts a worse or NaN one.
//! Here every accepted step strictly decreases `|F|^2` (Armijo backtracking on
//! the Newton direction, then Levenberg-Marquardt steps when the Newton
//! direction does not descend), a non-finite residual is never converged, and a
//! start that stalls is followed by others:
//!
//! 1. Newton from the previous step's tensions (the common, cheap case);
//! 2. continuation from the previous step's loading (pulls and friction
//!    directions) to this one, from the previous tensions, which solve it;
//! 3. Newton from the straight pose (equal tensions, no bend);
//! 4. continuation from the unloaded straight robot without friction, whose
//!    equilibrium is known in closed form, to this step's pulls and friction.
//!
//! Continuation moves the loading by a fraction `h` at a time, doubling `h`
//! after a converged stage and halving it after a failed one.

/// What the equilibrium is solved under: the servo-end pull of each tendon and
/// its friction direction (which scales the friction coefficient, so blending
/// it toward zero is continuation in friction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Loading {
    pub(crate) pull_mm: [f64; 4],
    pub(crate) dir: [f64; 4],
}

impl Loading {
    /// `self` moved a fraction `s` toward `to`; exactly `to` at `s = 1`.
    fn toward(&self, to: &Loading, s: f64) -> Loading {
        if s >= 1.0 {
            return *to;
        }
        Loading {
            pull_mm: std::array::from_fn(|i| {
                self.pull_mm[i] + s * (to.pull_mm[i] - self.pull_mm[i])
            }),
            dir: std::array::from_fn(|i| self.dir[i] + s * (to.dir[i] - self.dir[i])),
        }
    }
}

/// Residual `F` (mm) and Jacobian `dF/dT` of the equilibrium at given tensions.
pub(crate) type Residual<'a> = dyn FnMut(&Loading, &[f64; 4]) -> ([f64; 4], [[f64; 4]; 4]) + 'a;

/// How hard the solve may try.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Settings {
    /// Converged when every `|F_i|` is below this (and finite).
    pub(crate) tolerance_mm: f64,
    /// Newton iterations one start or one continuation stage may take.
    pub(crate) max_iterations: usize,
    /// Tensions are kept `>= 0` (slack on: tendons carry no compression).
    pub(crate) non_negative: bool,
}

/// A failed solve: the best residual seen and the tensions it was seen at.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Failure {
    pub(crate) iterations: usize,
    pub(crate) residual_mm: f64,
    pub(crate) tension_n: [f64; 4],
}

/// The smallest continuation stage, as a fraction of the step's loading change.
const MIN_STAGE: f64 = 1.0 / 1024.0;
/// Stages one continuation may take, converged or not.
const MAX_STAGES: usize = 96;
/// Smallest Newton step fraction the backtracking tries.
const MIN_ALPHA: f64 = 1.0 / 1024.0;
/// Armijo constant: the decrease of `|F|^2` an accepted step must achieve.
const ARMIJO: f64 = 1e-4;

/// Largest `|F_i|`; infinite when any component is not finite, so that a NaN
/// residual never counts as converged (`f64::max` would drop it).
pub(crate) fn norm_inf(f: &[f64; 4]) -> f64 {
    let mut m: f64 = 0.0;
    for x in f {
        if !x.is_finite() {
            return f64::INFINITY;
        }
        m = m.max(x.abs());
    }
    m
}

fn norm2_sq(f: &[f64; 4]) -> f64 {
    f.iter().map(|x| x * x).sum()
}

/// Solves `a x = b` for a 4 x 4 system by Gaussian elimination with partial
/// pivoting; `None` when a pivot vanishes or the result is not finite.
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    for col in 0..4 {
        let piv = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-300 || !a[piv][col].is_finite() {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..4 {
            let m = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (v, pv) in a[row].iter_mut().zip(pivot_row).skip(col) {
                *v -= m * pv;
            }
            b[row] -= m * b[col];
        }
    }
    let mut x = [0.0; 4];
    for row in (0..4).rev() {
        let mut s = b[row];
        for k in row + 1..4 {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The outcome of one Newton run from one start.
struct Run {
    tension_n: [f64; 4],
    residual_mm: f64,
    iterations: usize,
    converged: bool,
}

/// Newton from `t` under `load`, every accepted step decreasing `|F|^2`.
/// On convergence the last residual evaluation was at the returned tensions.
fn newton(res: &mut Residual, load: &Loading, t0: [f64; 4], s: &Settings) -> Run {
    let mut t = t0;
    let (mut f, mut jac) = res(load, &t);
    let mut run = Run {
        tension_n: t,
        residual_mm: norm_inf(&f),
        iterations: 0,
        converged: false,
    };
    loop {
        let r = norm_inf(&f);
        run.tension_n = t;
        run.residual_mm = r;
        if r <= s.tolerance_mm {
            run.converged = true;
            return run;
        }
        if !r.is_finite() || run.iterations >= s.max_iterations {
            return run;
        }
        run.iterations += 1;
        let phi0 = norm2_sq(&f);
        let project = |x: [f64; 4]| {
            if s.non_negative {
                x.map(|v| v.max(0.0))
            } else {
                x
            }
        };
        let mut accepted = None;
        if let Some(delta) = solve4(jac, f.map(|x| -x)) {
            let mut alpha = 1.0;
            while alpha >= MIN_ALPHA {
                let trial = project(std::array::from_fn(|i| t[i] + alpha * delta[i]));
                let (ft, jt) = res(load, &trial);
                // A non-finite trial compares false and is rejected.
                if norm2_sq(&ft) <= (1.0 - 2.0 * ARMIJO * alpha) * phi0 {
                    accepted = Some((trial, ft, jt));
                    break;
                }
                alpha *= 0.5;
            }
        }
        if accepted.is_none() {
            accepted = levenberg_marquardt(res, load, &t, &f, &jac, phi0, &project);
        }
        let Some((trial, ft, jt)) = accepted else {
            return run;
        };
        t = trial;
        f = ft;
        jac = jt;
    }
}

type Accepted = ([f64; 4], [f64; 4], [[f64; 4]; 4]);

/// Steps `(J^T J + lambda I) d = -J^T F` with growing `lambda`, from near
/// Gauss-Newton toward short steepest-descent steps; the first that decreases
/// `|F|^2` is taken.
fn levenberg_marquardt(
    res: &mut Residual,
    load: &Loading,
    t: &[f64; 4],
    f: &[f64; 4],
    jac: &[[f64; 4]; 4],
    phi0: f64,
    project: &dyn Fn([f64; 4]) -> [f64; 4],
) -> Option<Accepted> {
    let mut jtj = [[0.0; 4]; 4];
    let mut g = [0.0; 4];
    for a in 0..4 {
        for b in 0..4 {
            jtj[a][b] = (0..4).map(|k| jac[k][a] * jac[k][b]).sum();
        }
        g[a] = (0..4).map(|k| jac[k][a] * f[k]).sum();
    }
    let scale = (0..4).map(|a| jtj[a][a]).fold(0.0, f64::max);
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let mut lambda = 1e-8 * scale;
    for _ in 0..16 {
        let mut a = jtj;
        for (k, row) in a.iter_mut().enumerate() {
            row[k] += lambda;
        }
        if let Some(delta) = solve4(a, g.map(|x| -x)) {
            let trial = project(std::array::from_fn(|i| t[i] + delta[i]));
            let (ft, jt) = res(load, &trial);
            if norm2_sq(&ft) < phi0 {
                return Some((trial, ft, jt));
            }
        }
        lambda *= 10.0;
    }
    None
}

/// Continuation from `from` (where `t` is, or nearly is, an equilibrium) to `to`.
fn continuation(
    res: &mut Residual,
    from: &Loading,
    to: &Loading,
    t0: [f64; 4],
    s: &Settings,
    iterations: &mut usize,
) -> Option<[f64; 4]> {
    let mut t = t0;
    let mut done = 0.0;
    let mut h: f64 = 0.5;
    for _ in 0..MAX_STAGES {
        let next = (done + h).min(1.0);
        let run = newton(res, &from.toward(to, next), t, s);
        *iterations += run.iterations;
        if run.converged {
            t = run.tension_n;
            if next >= 1.0 {
                return Some(t);
            }
            done = next;
            h *= 2.0;
        } else {
            h *= 0.5;
            if h < MIN_STAGE {
                return None;
            }
        }
    }
    None
}

/// Solves the equilibrium under `target`, trying the starts of the module doc
/// in order. `previous` is the last converged loading and its tensions;
/// `straight` the equilibrium of the unloaded, frictionless straight robot
/// (`Loading` all zero). On success the last residual evaluation was at the
/// returned tensions under `target`; returns them with the iterations spent.
pub(crate) fn solve(
    res: &mut Residual,
    target: &Loading,
    previous: (&Loading, [f64; 4]),
    straight_n: [f64; 4],
    s: &Settings,
) -> Result<([f64; 4], usize), Failure> {
    let first = newton(res, target, previous.1, s);
    let mut iterations = first.iterations;
    if first.converged {
        return Ok((first.tension_n, iterations));
    }
    let mut best = first;
    if let Some(t) = continuation(res, previous.0, target, previous.1, s, &mut iterations) {
        return Ok((t, iterations));
    }
    let straight = newton(res, target, straight_n, s);
    iterations += straight.iterations;
    if straight.converged {
        return Ok((straight.tension_n, iterations));
    }
    if straight.residual_mm < best.residual_mm || !best.residual_mm.is_finite() {
        best = straight;
    }
    let unloaded = Loading {
        pull_mm: [0.0; 4],
        dir: [0.0; 4],
    };
    if let Some(t) = continuation(res, &unloaded, target, straight_n, s, &mut iterations) {
        return Ok((t, iterations));
    }
    Err(Failure {
        iterations,
        residual_mm: best.residual_mm,
        tension_n: best.tension_n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_residual_is_never_converged() {
        assert_eq!(norm_inf(&[f64::NAN; 4]), f64::INFINITY);
        assert_eq!(norm_inf(&[0.0, f64::NAN, 0.0, 0.0]), f64::INFINITY);
        assert_eq!(
            norm_inf(&[0.0, -2.0, 1.0, f64::NEG_INFINITY]),
            f64::INFINITY
        );
        assert_eq!(norm_inf(&[0.0, -2.0, 1.0, 0.5]), 2.0);
    }

    #[test]
    fn a_residual_that_turns_nan_away_from_the_start_is_not_accepted() {
        // F(T) = T - 3 for T < 2, NaN beyond: the full Newton step from 0
        // lands at 3, in the NaN region; no step may be accepted that does
        // not decrease |F|, and the solve must not report success.
        let mut res = |_: &Loading, t: &[f64; 4]| {
            let f = t.map(|v| if v < 2.0 { v - 3.0 } else { f64::NAN });
            let mut j = [[0.0; 4]; 4];
            for (k, row) in j.iter_mut().enumerate() {
                row[k] = 1.0;
            }
            (f, j)
        };
        let load = Loading {
            pull_mm: [0.0; 4],
            dir: [0.0; 4],
        };
        let s = Settings {
            tolerance_mm: 1e-10,
            max_iterations: 60,
            non_negative: true,
        };
        let out = solve(&mut res, &load, (&load, [0.0; 4]), [0.0; 4], &s);
        let err = out.expect_err("no equilibrium exists where F is finite");
        assert!(err.residual_mm.is_finite() && err.residual_mm > 0.9);
        assert!(err.tension_n.iter().all(|t| t.is_finite() && *t < 2.0));
    }
}
