//! Reference trajectories.

/// A circle in the y-z plane, traversed from +y toward +z (the sense in which
/// the collection turns `phi`).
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
            center_mm: [45.0, 0.0, 0.0],
            radius_mm: 30.0,
            angular_speed_rad_per_s: 0.628,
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
