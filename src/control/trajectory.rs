//! Reference trajectories: the paper's circle and the [`Reference`] every
//! trajectory the tracker follows implements.

/// Where every named trajectory is centred: the paper's circle's centre, on the
/// robot's axis at x = 45 mm.
pub const PAPER_CENTER_MM: [f64; 3] = [45.0, 0.0, 0.0];

/// The paper's circle's radius, mm (60 mm diameter), and the size every named
/// trajectory takes by default.
pub const PAPER_RADIUS_MM: f64 = 30.0;

/// The collection's angular speed, which the paper's circle keeps.
pub const PAPER_ANGULAR_SPEED_RAD_PER_S: f64 = 0.628;

/// A reference the tip should follow, periodic with one lap of `period_s`.
pub trait Reference {
    /// Time for one lap, s: the tracker runs whole laps.
    fn period_s(&self) -> f64;
    /// The reference point at time `t_s` (mm, the tracker's axes).
    fn target(&self, t_s: f64) -> [f64; 3];
}

/// A circle in the y-z plane, traversed from +y toward +z (the sense in which
/// the collection turns `phi`) for a positive angular speed, the other way for
/// a negative one.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Circle {
    pub center_mm: [f64; 3],
    pub radius_mm: f64,
    pub angular_speed_rad_per_s: f64,
    /// Angle at `t = 0`, measured from +y toward +z.
    pub phase_rad: f64,
}

impl Circle {
    /// The paper's reference: 60 mm diameter in the y-z plane at x = 45 mm,
    /// at the collection's 0.628 rad/s.
    pub fn paper() -> Self {
        Self {
            center_mm: PAPER_CENTER_MM,
            radius_mm: PAPER_RADIUS_MM,
            angular_speed_rad_per_s: PAPER_ANGULAR_SPEED_RAD_PER_S,
            phase_rad: 0.0,
        }
    }

    /// Time for one lap, s.
    pub fn period_s(&self) -> f64 {
        std::f64::consts::TAU / self.angular_speed_rad_per_s.abs()
    }

    /// The reference point at time `t_s`.
    pub fn target(&self, t_s: f64) -> [f64; 3] {
        let a = self.phase_rad + self.angular_speed_rad_per_s * t_s;
        [
            self.center_mm[0],
            self.center_mm[1] + self.radius_mm * a.cos(),
            self.center_mm[2] + self.radius_mm * a.sin(),
        ]
    }
}

impl Reference for Circle {
    fn period_s(&self) -> f64 {
        Circle::period_s(self)
    }
    fn target(&self, t_s: f64) -> [f64; 3] {
        Circle::target(self, t_s)
    }
}
