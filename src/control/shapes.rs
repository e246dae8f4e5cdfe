//! The named trajectories beyond the paper's circle. Each lies in the y-z
//! plane at the paper's circle's x, centred where it is, within its radius, so
//! a shape of the default size stays in the workspace the circle uses.

use super::trajectory::Reference;

/// Position within the lap, in `[0, 1)`.
fn lap_fraction(t_s: f64, period_s: f64) -> f64 {
    (t_s / period_s).rem_euclid(1.0)
}

/// A figure eight (lemniscate of Gerono): `y = A sin(w t)`,
/// `z = (A / 2) sin(2 w t)` about the centre, `w = 2 pi / period`. It crosses
/// itself at the centre at `t = 0` and half a lap later, reversing the sense
/// of turning there; the lobes reach `y = +-A`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FigureEight {
    pub center_mm: [f64; 3],
    /// Half the width along y, mm.
    pub amplitude_mm: f64,
    pub period_s: f64,
}

impl Reference for FigureEight {
    fn period_s(&self) -> f64 {
        self.period_s
    }
    fn target(&self, t_s: f64) -> [f64; 3] {
        let a = std::f64::consts::TAU * lap_fraction(t_s, self.period_s);
        [
            self.center_mm[0],
            self.center_mm[1] + self.amplitude_mm * a.sin(),
            self.center_mm[2] + 0.5 * self.amplitude_mm * (2.0 * a).sin(),
        ]
    }
}

/// Straight lines at constant speed, back and forth through the centre: the
/// first half lap along y (centre, `+A` at 1/8 lap, `-A` at 3/8, centre at
/// 1/2), the second along z (`+A` at 5/8, `-A` at 7/8). Every turning point
/// is a full reversal of one tendon pair's motion.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Lines {
    pub center_mm: [f64; 3],
    /// Distance from the centre to each turning point, mm.
    pub half_length_mm: f64,
    pub period_s: f64,
}

/// The triangle wave 0 -> 1 -> -1 -> 0 over `s` in `[0, 1)`.
fn triangle(s: f64) -> f64 {
    if s < 0.25 {
        4.0 * s
    } else if s < 0.75 {
        2.0 - 4.0 * s
    } else {
        4.0 * s - 4.0
    }
}

impl Reference for Lines {
    fn period_s(&self) -> f64 {
        self.period_s
    }
    fn target(&self, t_s: f64) -> [f64; 3] {
        let u = lap_fraction(t_s, self.period_s);
        let (dy, dz) = if u < 0.5 {
            (triangle(2.0 * u), 0.0)
        } else {
            (0.0, triangle(2.0 * u - 1.0))
        };
        [
            self.center_mm[0],
            self.center_mm[1] + self.half_length_mm * dy,
            self.center_mm[2] + self.half_length_mm * dz,
        ]
    }
}

/// An Archimedean spiral out from the centre to `radius_mm` in the first half
/// lap and back in along the same sense of turning in the second, making
/// `turns` turns in all (from +y toward +z); the lap starts and ends at the
/// centre, so laps join without a jump.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Spiral {
    pub center_mm: [f64; 3],
    pub radius_mm: f64,
    pub turns: f64,
    pub period_s: f64,
}

impl Reference for Spiral {
    fn period_s(&self) -> f64 {
        self.period_s
    }
    fn target(&self, t_s: f64) -> [f64; 3] {
        let u = lap_fraction(t_s, self.period_s);
        let r = self.radius_mm * (1.0 - (1.0 - 2.0 * u).abs());
        let a = std::f64::consts::TAU * self.turns * u;
        [
            self.center_mm[0],
            self.center_mm[1] + r * a.cos(),
            self.center_mm[2] + r * a.sin(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::trajectory::PAPER_CENTER_MM as C;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
    }

    #[test]
    fn figure_eight_crosses_at_the_centre_and_reaches_its_lobes() {
        let f = FigureEight {
            center_mm: C,
            amplitude_mm: 30.0,
            period_s: 8.0,
        };
        assert!(close(f.target(0.0), C));
        assert!(close(f.target(4.0), C));
        assert!(close(f.target(2.0), [45.0, 30.0, 0.0]));
        assert!(close(f.target(6.0), [45.0, -30.0, 0.0]));
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(f.target(1.0), [45.0, 30.0 * s, 15.0]));
        // The two passes through the centre cross: z rises on one, falls on the other.
        let (a, b) = (f.target(0.01)[2], f.target(4.01)[2]);
        assert!(a > 0.0 && b > 0.0, "{a} {b}");
        assert!(f.target(3.99)[2] < 0.0 && f.target(7.99)[2] < 0.0);
        assert!(close(f.target(8.0), f.target(0.0)));
    }

    #[test]
    fn lines_turn_at_their_ends_and_alternate_axes() {
        let l = Lines {
            center_mm: C,
            half_length_mm: 20.0,
            period_s: 8.0,
        };
        for (t, p) in [
            (0.0, [45.0, 0.0, 0.0]),
            (1.0, [45.0, 20.0, 0.0]),
            (2.0, [45.0, 0.0, 0.0]),
            (3.0, [45.0, -20.0, 0.0]),
            (4.0, [45.0, 0.0, 0.0]),
            (5.0, [45.0, 0.0, 20.0]),
            (7.0, [45.0, 0.0, -20.0]),
            (0.5, [45.0, 10.0, 0.0]),
            (8.0, [45.0, 0.0, 0.0]),
        ] {
            assert!(close(l.target(t), p), "t = {t}: {:?}", l.target(t));
        }
        // A turning point: the y velocity changes sign there.
        assert!(l.target(0.99)[1] < 20.0 && l.target(1.01)[1] < 20.0);
    }

    #[test]
    fn spiral_grows_to_its_radius_and_returns() {
        let s = Spiral {
            center_mm: C,
            radius_mm: 30.0,
            turns: 2.0,
            period_s: 20.0,
        };
        let r = |t: f64| {
            let p = s.target(t);
            (p[1] - C[1]).hypot(p[2] - C[2])
        };
        assert!(r(0.0).abs() < 1e-12);
        assert!((r(10.0) - 30.0).abs() < 1e-9);
        assert!((r(5.0) - 15.0).abs() < 1e-9 && (r(15.0) - 15.0).abs() < 1e-9);
        // Half a lap at two turns is one turn: back on +y at the full radius.
        assert!(close(s.target(10.0), [45.0, 30.0, 0.0]));
        // A quarter turn in: +z.
        assert!(close(s.target(2.5), [45.0, 0.0, 7.5]));
        assert!((0..200).all(|k| r(k as f64 * 0.1) <= 30.0 + 1e-9));
    }
}
