//! The trajectories `track --trajectory` knows by name, and [`Trajectory`],
//! any of them or a file.

use std::f64::consts::TAU;
use std::path::Path;

use super::errors::TrajectoryError;
use super::shapes::{FigureEight, Lines, Spiral};
use super::trajectory::{
    Circle, PAPER_ANGULAR_SPEED_RAD_PER_S, PAPER_CENTER_MM, PAPER_RADIUS_MM, Reference,
};
use super::trajectory_file::Sampled;

/// The names, in the order help lists them.
pub const TRAJECTORY_NAMES: [&str; 5] = ["circle", "circle-cw", "figure-eight", "lines", "spiral"];

/// Size and speed of a named trajectory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ShapeParams {
    /// Time for one lap, s; `None`: the shape's default ([`default_period_s`]).
    pub period_s: Option<f64>,
    /// The circle's and the spiral's radius, the figure eight's half width,
    /// the lines' half length, mm.
    pub radius_mm: f64,
    /// Spiral: turns per lap (half out, half back in).
    pub turns: f64,
}

impl Default for ShapeParams {
    fn default() -> Self {
        Self {
            period_s: None,
            radius_mm: PAPER_RADIUS_MM,
            turns: 2.0,
        }
    }
}

/// The paper's lap: 2 pi / 0.628 rad/s, about 10 s.
pub fn paper_period_s() -> f64 {
    TAU / PAPER_ANGULAR_SPEED_RAD_PER_S
}

/// A shape's lap time when none is given: the paper's lap for all but the
/// spiral, which takes one paper lap per turn so it turns at the circle's
/// angular speed.
pub fn default_period_s(name: &str, turns: f64) -> f64 {
    if name == "spiral" {
        paper_period_s() * turns
    } else {
        paper_period_s()
    }
}

/// Any trajectory `track` follows.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Trajectory {
    Circle(Circle),
    FigureEight(FigureEight),
    Lines(Lines),
    Spiral(Spiral),
    File(Sampled),
}

fn positive(field: &'static str, value: f64) -> Result<f64, TrajectoryError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(TrajectoryError::BadParameter {
            field,
            value,
            expected: "a finite number > 0",
        })
    }
}

impl Trajectory {
    /// The named trajectory `name` (one of [`TRAJECTORY_NAMES`]), or `None` for
    /// another name. `circle` with the default parameters is exactly
    /// [`Circle::paper`].
    pub fn named(name: &str, p: &ShapeParams) -> Option<Result<Self, TrajectoryError>> {
        if !TRAJECTORY_NAMES.contains(&name) {
            return None;
        }
        Some(Self::build(name, p))
    }

    fn build(name: &str, p: &ShapeParams) -> Result<Self, TrajectoryError> {
        let radius_mm = positive("radius_mm", p.radius_mm)?;
        let turns = positive("turns", p.turns)?;
        let period_s = match p.period_s {
            Some(v) => Some(positive("period_s", v)?),
            None => None,
        };
        let period = period_s.unwrap_or_else(|| default_period_s(name, turns));
        let circle = |sign: f64| {
            let paper = Circle::paper();
            Circle {
                radius_mm,
                // Unchanged bits for the default, so today's numbers stay.
                angular_speed_rad_per_s: sign
                    * period_s.map_or(paper.angular_speed_rad_per_s, |t| TAU / t),
                ..paper
            }
        };
        Ok(match name {
            "circle" => Self::Circle(circle(1.0)),
            "circle-cw" => Self::Circle(circle(-1.0)),
            "figure-eight" => Self::FigureEight(FigureEight {
                center_mm: PAPER_CENTER_MM,
                amplitude_mm: radius_mm,
                period_s: period,
            }),
            "lines" => Self::Lines(Lines {
                center_mm: PAPER_CENTER_MM,
                half_length_mm: radius_mm,
                period_s: period,
            }),
            "spiral" => Self::Spiral(Spiral {
                center_mm: PAPER_CENTER_MM,
                radius_mm,
                turns,
                period_s: period,
            }),
            _ => unreachable!("checked against TRAJECTORY_NAMES"),
        })
    }

    /// A trajectory file (see [`Sampled::from_csv`]).
    pub fn from_csv(path: &Path) -> Result<Self, TrajectoryError> {
        Sampled::from_csv(path).map(Self::File)
    }

    fn inner(&self) -> &dyn Reference {
        match self {
            Self::Circle(c) => c,
            Self::FigureEight(f) => f,
            Self::Lines(l) => l,
            Self::Spiral(s) => s,
            Self::File(s) => s,
        }
    }
}

impl Reference for Trajectory {
    fn period_s(&self) -> f64 {
        self.inner().period_s()
    }
    fn target(&self, t_s: f64) -> [f64; 3] {
        self.inner().target(t_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(name: &str, p: ShapeParams) -> Trajectory {
        Trajectory::named(name, &p).unwrap().unwrap()
    }

    #[test]
    fn default_circle_is_the_papers_and_cw_runs_the_other_way() {
        assert_eq!(
            get("circle", ShapeParams::default()),
            Trajectory::Circle(Circle::paper())
        );
        let ccw = get("circle", ShapeParams::default());
        let cw = get("circle-cw", ShapeParams::default());
        for t in [0.0, 0.7, 2.5, 6.1] {
            let (a, b) = (ccw.target(t), cw.target(t));
            // Mirror images in z: same y, opposite z about the centre, same radius.
            assert!((a[1] - b[1]).abs() < 1e-12 && (a[2] + b[2]).abs() < 1e-12);
            assert!((a[1].hypot(a[2]) - 30.0).abs() < 1e-9 && a[0] == 45.0);
        }
        // Counter-clockwise (+y toward +z) a quarter lap in reaches +z; clockwise -z.
        let q = ccw.period_s() / 4.0;
        assert!((ccw.target(q)[2] - 30.0).abs() < 1e-9);
        assert!((cw.target(q)[2] + 30.0).abs() < 1e-9);
        assert_eq!(cw.period_s(), ccw.period_s());
    }

    #[test]
    fn period_and_radius_set_speed_and_size() {
        let p = ShapeParams {
            period_s: Some(4.0),
            radius_mm: 20.0,
            ..ShapeParams::default()
        };
        for name in TRAJECTORY_NAMES {
            let t = get(name, p);
            assert!((t.period_s() - 4.0).abs() < 1e-12, "{name}");
            let far = (0..400)
                .map(|k| {
                    let x = t.target(k as f64 * 0.01);
                    assert_eq!(x[0], 45.0);
                    x[1].hypot(x[2])
                })
                .fold(0.0, f64::max);
            assert!(far <= 20.0 + 1e-9 && far > 19.0, "{name}: {far}");
        }
        let c = get("circle", p);
        assert!((c.target(1.0)[2] - 20.0).abs() < 1e-9);
        assert!(Trajectory::named("square", &p).is_none());
        for bad in [0.0, -1.0, f64::NAN] {
            let q = ShapeParams {
                period_s: Some(bad),
                ..p
            };
            let e = Trajectory::named("lines", &q).unwrap().unwrap_err();
            assert!(e.to_string().contains("period_s"), "{e}");
        }
        assert_eq!(
            get("spiral", ShapeParams::default()).period_s(),
            2.0 * paper_period_s()
        );
    }
}
