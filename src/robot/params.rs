//! The robot's description: geometry, materials, actuators, sensor and the
//! switchable physical effects. Every field carries its unit in its name; the
//! defaults are the paper's robot (docs/ROBOT.md gives the source or reasoning
//! for each number).

use serde::{Deserialize, Serialize};

use super::creep::TendonCreepParams;
use super::distortion::TrackerDistortionParams;
use super::errors::RobotError;
use super::gravity::GravityParams;
use super::guide_friction::{FrictionVariationParams, StickSlipParams};
use super::joints::JointParams;
use super::servo::ServoParams;
use super::tube::ConstraintTubeParams;

/// The physical effects of the simulator, each switchable (docs/ROBOT.md, "Effects").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Exact chord length of each tendon through the guide holes (else the
    /// first-order constant-curvature length `r * bend`).
    pub exact_tendon_path: bool,
    /// Capstan friction at the guides, with a stick/slip direction state.
    pub friction: bool,
    /// Tendon stretch under tension (else the tendons are rigid).
    pub tendon_elasticity: bool,
    /// Tendons carry no compression and start with a little loose length
    /// (else the pair is the bilateral idealisation of constant-curvature theory).
    pub slack: bool,
    /// Play in the servo gears and pulleys.
    pub backlash: bool,
    /// First-order lag of the elastic transmission.
    pub lag: bool,
    /// EM tracker bias and jitter on the measured tip.
    pub tracker_noise: bool,
    // The effects below came later (issue 17); a file written before them
    // leaves them out and gets the default robot's (on).
    /// Weight of the joints and the tip sensor in the joint equilibrium (`[gravity]`).
    #[serde(default = "on")]
    pub gravity: bool,
    /// The rigid constraint tube locks the joints it covers (`[constraint_tube]`).
    #[serde(default = "on")]
    pub constraint_tube: bool,
    /// Tendons lengthen with use (creep and wear), so the slack grows (`[tendon_creep]`).
    #[serde(default = "on")]
    pub tendon_creep: bool,
    /// Static friction above kinetic at the guides, rebuilt while a tendon dwells (`[stick_slip]`).
    #[serde(default = "on")]
    pub stick_slip: bool,
    /// The guide friction coefficient wanders along the run (`[friction_variation]`).
    #[serde(default = "on")]
    pub friction_variation: bool,
    /// Servos reach only positions on their resolution grid (`[servo]`).
    #[serde(default = "on")]
    pub servo_quantisation: bool,
    /// The servo encoders read their shaft with noise (`[servo]`).
    #[serde(default = "on")]
    pub encoder_noise: bool,
    /// Coulomb friction at the spherical joint surfaces, proportional to the
    /// tendons' compression of the column (`[joints]`).
    #[serde(default = "on")]
    pub joint_friction: bool,
    /// The silicone tube carries part of each joint's bend into the next (`[joints]`).
    #[serde(default = "on")]
    pub joint_coupling: bool,
    /// Smooth position-dependent field distortion of the EM tracker (`[tracker_distortion]`).
    #[serde(default = "on")]
    pub tracker_distortion: bool,
}

fn on() -> bool {
    true
}

/// Effect names as the CLI and TOML spell them, in field order.
pub const EFFECT_NAMES: [&str; 17] = [
    "exact_tendon_path",
    "friction",
    "tendon_elasticity",
    "slack",
    "backlash",
    "lag",
    "tracker_noise",
    "gravity",
    "constraint_tube",
    "tendon_creep",
    "stick_slip",
    "friction_variation",
    "servo_quantisation",
    "encoder_noise",
    "joint_friction",
    "joint_coupling",
    "tracker_distortion",
];

impl Effects {
    /// Every effect off: the ideal constant-curvature robot.
    pub fn none() -> Self {
        Self {
            exact_tendon_path: false,
            friction: false,
            tendon_elasticity: false,
            slack: false,
            backlash: false,
            lag: false,
            tracker_noise: false,
            gravity: false,
            constraint_tube: false,
            tendon_creep: false,
            stick_slip: false,
            friction_variation: false,
            servo_quantisation: false,
            encoder_noise: false,
            joint_friction: false,
            joint_coupling: false,
            tracker_distortion: false,
        }
    }

    /// The seven effects of the simulator before issue 17 (the robot whose
    /// error budget docs/ROBOT.md gave first): every later effect off.
    pub fn legacy() -> Self {
        Self {
            exact_tendon_path: true,
            friction: true,
            tendon_elasticity: true,
            slack: true,
            backlash: true,
            lag: true,
            tracker_noise: true,
            ..Self::none()
        }
    }

    /// Every effect on (the default robot).
    pub fn all() -> Self {
        Self {
            exact_tendon_path: true,
            friction: true,
            tendon_elasticity: true,
            slack: true,
            backlash: true,
            lag: true,
            tracker_noise: true,
            gravity: true,
            constraint_tube: true,
            tendon_creep: true,
            stick_slip: true,
            friction_variation: true,
            servo_quantisation: true,
            encoder_noise: true,
            joint_friction: true,
            joint_coupling: true,
            tracker_distortion: true,
        }
    }

    fn flag_mut(&mut self, name: &str) -> Result<&mut bool, RobotError> {
        Ok(match name {
            "exact_tendon_path" => &mut self.exact_tendon_path,
            "friction" => &mut self.friction,
            "tendon_elasticity" => &mut self.tendon_elasticity,
            "slack" => &mut self.slack,
            "backlash" => &mut self.backlash,
            "lag" => &mut self.lag,
            "tracker_noise" => &mut self.tracker_noise,
            "gravity" => &mut self.gravity,
            "constraint_tube" => &mut self.constraint_tube,
            "tendon_creep" => &mut self.tendon_creep,
            "stick_slip" => &mut self.stick_slip,
            "friction_variation" => &mut self.friction_variation,
            "servo_quantisation" => &mut self.servo_quantisation,
            "encoder_noise" => &mut self.encoder_noise,
            "joint_friction" => &mut self.joint_friction,
            "joint_coupling" => &mut self.joint_coupling,
            "tracker_distortion" => &mut self.tracker_distortion,
            _ => {
                return Err(RobotError::UnknownEffect {
                    name: name.to_string(),
                    known: EFFECT_NAMES.join(", "),
                });
            }
        })
    }

    /// Switches the effect called `name` (one of [`EFFECT_NAMES`]) on or off.
    pub fn set(&mut self, name: &str, on: bool) -> Result<(), RobotError> {
        *self.flag_mut(name)? = on;
        Ok(())
    }

    /// The names of the effects switched on, in [`EFFECT_NAMES`] order.
    pub fn on(&self) -> Vec<&'static str> {
        self.names_where(true)
    }

    /// The names of the effects switched off, in [`EFFECT_NAMES`] order:
    /// empty for [`Effects::all`], every name for [`Effects::none`].
    ///
    /// ```
    /// use tendon_ik::robot::Effects;
    /// let mut fx = Effects::all();
    /// fx.set("lag", false).unwrap();
    /// fx.set("gravity", false).unwrap();
    /// assert_eq!(fx.off(), ["lag", "gravity"]);
    /// assert_eq!(fx.on().len(), 15);
    /// assert!(Effects::all().off().is_empty());
    /// ```
    pub fn off(&self) -> Vec<&'static str> {
        self.names_where(false)
    }

    fn names_where(&self, on: bool) -> Vec<&'static str> {
        let mut copy = *self;
        EFFECT_NAMES
            .into_iter()
            .filter(|name| *copy.flag_mut(name).expect("every name is known") == on)
            .collect()
    }
}

impl Default for Effects {
    fn default() -> Self {
        Self::all()
    }
}

/// Everything that defines the virtual TSM. Read from TOML with every physical
/// field required; `effects` may be left out (all on).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    /// Identical spherical joints in the bending section (paper: 21).
    pub n_joints: usize,
    /// Outer diameter of each joint (paper: 7.5 mm).
    pub joint_outer_diameter_mm: f64,
    /// Inner diameter of each joint, the central cavity (paper: 5 mm).
    pub joint_inner_diameter_mm: f64,
    /// Distance between successive joint centres; the bending length is `n_joints * pitch`.
    pub joint_pitch_mm: f64,
    /// Radius of the tendon guide holes from the axis; must lie inside the wall.
    pub tendon_guide_radius_mm: f64,
    /// Bending stiffness of the silicone tube at one joint (moment per bend angle).
    pub joint_stiffness_nmm_per_rad: f64,
    /// Axial stiffness `E * A` of one tendon.
    pub tendon_axial_stiffness_n: f64,
    /// Tendon length from the pulley to the bending section (through the shaft).
    pub tendon_free_length_mm: f64,
    /// Tension set in every tendon at assembly, with the robot straight.
    pub tendon_pretension_n: f64,
    /// Loose length each tendon has gained in use (the paper's "slack after running a while").
    pub tendon_initial_slack_mm: f64,
    /// Coulomb coefficient between tendon and guide (capstan `exp(-mu * wrap)`).
    pub friction_coefficient: f64,
    /// Wrap angle of each tendon where it turns from the shaft into the bending section.
    pub entry_wrap_rad: f64,
    /// Tendon travel over which friction goes from sticking to fully sliding after a reversal.
    pub friction_presliding_mm: f64,
    /// Servo pulley radius: tendon displacement = radius * servo angle.
    pub pulley_radius_mm: f64,
    /// Servo travel, symmetric: commands are clamped to `[-travel, travel]`.
    pub servo_travel_deg: f64,
    /// Full width of the play in each servo's gears and pulley.
    pub backlash_deg: f64,
    /// Time constant of the first-order lag of the elastic transmission.
    pub lag_time_constant_s: f64,
    /// Stage travel: insertion commands are clamped to `[min, max]`.
    pub insertion_min_mm: f64,
    pub insertion_max_mm: f64,
    /// x of the bending section's base when the stage is at insertion 0.
    pub base_x_at_zero_insertion_mm: f64,
    /// RMS length of the tracker's per-session bias vector (3-D).
    pub tracker_bias_rms_mm: f64,
    /// RMS length of the tracker's white jitter vector (3-D).
    pub tracker_jitter_rms_mm: f64,
    /// Newton stops when every tendon's length residual is below this.
    pub solver_tolerance_mm: f64,
    /// Newton gives up (a [`super::SimError`]) after this many iterations.
    pub solver_max_iterations: usize,
    #[serde(default)]
    pub effects: Effects,
    // The sections below came with issue 17; a file without one gets the
    // default robot's values (docs/ROBOT.md gives their sources). Within a
    // section every field is required.
    #[serde(default)]
    pub gravity: GravityParams,
    #[serde(default)]
    pub constraint_tube: ConstraintTubeParams,
    #[serde(default)]
    pub tendon_creep: TendonCreepParams,
    #[serde(default)]
    pub stick_slip: StickSlipParams,
    #[serde(default)]
    pub friction_variation: FrictionVariationParams,
    #[serde(default)]
    pub servo: ServoParams,
    #[serde(default)]
    pub joints: JointParams,
    #[serde(default)]
    pub tracker_distortion: TrackerDistortionParams,
}

impl Default for RobotParams {
    fn default() -> Self {
        Self {
            n_joints: 21,
            joint_outer_diameter_mm: 7.5,
            joint_inner_diameter_mm: 5.0,
            joint_pitch_mm: 3.5,
            tendon_guide_radius_mm: 3.125,
            joint_stiffness_nmm_per_rad: 50.0,
            tendon_axial_stiffness_n: 150.0,
            tendon_free_length_mm: 300.0,
            tendon_pretension_n: 1.0,
            tendon_initial_slack_mm: 0.3,
            friction_coefficient: 0.2,
            entry_wrap_rad: 0.5,
            friction_presliding_mm: 0.3,
            pulley_radius_mm: 5.0,
            servo_travel_deg: 90.0,
            backlash_deg: 1.5,
            lag_time_constant_s: 0.1,
            insertion_min_mm: 0.0,
            insertion_max_mm: 40.0,
            base_x_at_zero_insertion_mm: -40.0,
            tracker_bias_rms_mm: 0.9,
            tracker_jitter_rms_mm: 1.072,
            solver_tolerance_mm: 1e-10,
            solver_max_iterations: 60,
            effects: Effects::all(),
            gravity: GravityParams::default(),
            constraint_tube: ConstraintTubeParams::default(),
            tendon_creep: TendonCreepParams::default(),
            stick_slip: StickSlipParams::default(),
            friction_variation: FrictionVariationParams::default(),
            servo: ServoParams::default(),
            joints: JointParams::default(),
            tracker_distortion: TrackerDistortionParams::default(),
        }
    }
}

/// The friction feedback gain a robot must stay below (see [`RobotParams::check`]).
pub const MAX_FRICTION_GAIN: f64 = 1.0;

/// Lengths, in mm, beyond which a position or noise level is refused: far past
/// any manipulator, and small enough that sums of squares over the longest
/// run stay finite.
pub const MAX_LENGTH_MM: f64 = 1e6;

fn field_err(field: &'static str, value: impl std::fmt::Display, allowed: &str) -> RobotError {
    RobotError::InvalidField {
        field,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// `[low, 1e6] mm` and why.
fn bounded_length(low: &str) -> String {
    format!(
        "{low} ..= {MAX_LENGTH_MM:e} mm (a kilometre: beyond it squared distances \
         overflow in the error metrics)"
    )
}

fn positive(field: &'static str, v: f64, unit: &str) -> Result<(), RobotError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(field_err(field, v, &format!("> 0 {unit}")))
    }
}

fn non_negative(field: &'static str, v: f64, unit: &str) -> Result<(), RobotError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(field_err(field, v, &format!(">= 0 {unit}")))
    }
}

impl RobotParams {
    /// How far above `friction_coefficient` the guide friction can rise
    /// with the effects switched on (static friction, the wander).
    pub fn peak_friction_factor(&self) -> f64 {
        let mut f = 1.0;
        if self.effects.stick_slip {
            f *= self.stick_slip.static_ratio.max(1.0);
        }
        if self.effects.friction_variation {
            f *= self.friction_variation.max_factor();
        }
        if f.is_finite() { f } else { 1.0 }
    }

    /// Checks every field; the error names the first bad field and its allowed range.
    pub fn check(&self) -> Result<(), RobotError> {
        // The sections first: the friction limit below reads two of them.
        self.gravity.check()?;
        self.tendon_creep.check()?;
        self.stick_slip.check()?;
        self.friction_variation.check()?;
        self.servo.check()?;
        self.joints.check()?;
        self.tracker_distortion.check()?;
        if !(1..=200).contains(&self.n_joints) {
            return Err(field_err("n_joints", self.n_joints, "1 ..= 200 joints"));
        }
        positive(
            "joint_outer_diameter_mm",
            self.joint_outer_diameter_mm,
            "mm",
        )?;
        positive(
            "joint_inner_diameter_mm",
            self.joint_inner_diameter_mm,
            "mm",
        )?;
        if self.joint_inner_diameter_mm >= self.joint_outer_diameter_mm {
            return Err(field_err(
                "joint_inner_diameter_mm",
                self.joint_inner_diameter_mm,
                &format!(
                    "> 0 mm and below joint_outer_diameter_mm = {}",
                    self.joint_outer_diameter_mm
                ),
            ));
        }
        positive("joint_pitch_mm", self.joint_pitch_mm, "mm")?;
        let (r_in, r_out) = (
            self.joint_inner_diameter_mm / 2.0,
            self.joint_outer_diameter_mm / 2.0,
        );
        let r = self.tendon_guide_radius_mm;
        if !(r.is_finite() && r > r_in && r < r_out) {
            return Err(field_err(
                "tendon_guide_radius_mm",
                r,
                &format!("inside the joint wall, ({r_in}, {r_out}) mm"),
            ));
        }
        positive(
            "joint_stiffness_nmm_per_rad",
            self.joint_stiffness_nmm_per_rad,
            "N mm/rad",
        )?;
        positive(
            "tendon_axial_stiffness_n",
            self.tendon_axial_stiffness_n,
            "N",
        )?;
        non_negative("tendon_free_length_mm", self.tendon_free_length_mm, "mm")?;
        non_negative("tendon_pretension_n", self.tendon_pretension_n, "N")?;
        non_negative(
            "tendon_initial_slack_mm",
            self.tendon_initial_slack_mm,
            "mm",
        )?;
        for (field, v) in [
            ("joint_outer_diameter_mm", self.joint_outer_diameter_mm),
            ("joint_pitch_mm", self.joint_pitch_mm),
            ("tendon_free_length_mm", self.tendon_free_length_mm),
            ("tendon_initial_slack_mm", self.tendon_initial_slack_mm),
            ("pulley_radius_mm", self.pulley_radius_mm),
        ] {
            if v > MAX_LENGTH_MM {
                return Err(field_err(field, v, &bounded_length("0 mm")));
            }
        }
        let mu = self.friction_coefficient;
        if !(mu.is_finite() && (0.0..=2.0).contains(&mu)) {
            return Err(field_err("friction_coefficient", mu, "0 ..= 2"));
        }
        if self.effects.friction && mu > 0.0 {
            // A bend adds wrap at every later guide; a released tendon sliding
            // outward gains tension with wrap (capstan), and that tension bends
            // the joints further. Its loop gain is mu * r_g * N * T_pre / k_j:
            // at 1 or more a bend feeds itself and the quasi-static chain has no
            // equilibrium near the commanded pose (it would snap through to
            // joint bends far past any spherical joint's range).
            // The largest coefficient the guides can reach counts: static
            // friction and the wander along the run raise it.
            let peak = self.peak_friction_factor();
            let gain = peak * mu * r * self.n_joints as f64 * self.tendon_pretension_n
                / self.joint_stiffness_nmm_per_rad;
            if gain.is_nan() || gain >= MAX_FRICTION_GAIN {
                let limit = MAX_FRICTION_GAIN * self.joint_stiffness_nmm_per_rad
                    / (peak * r * self.n_joints as f64 * self.tendon_pretension_n);
                return Err(field_err(
                    "friction_coefficient",
                    mu,
                    &format!(
                        "below {} for this robot: the friction feedback gain \
                         peak factor {peak:.3} (stick_slip, friction_variation) * \
                         friction_coefficient * tendon_guide_radius_mm * n_joints * \
                         tendon_pretension_n ({}) / joint_stiffness_nmm_per_rad is {} and must \
                         be below {MAX_FRICTION_GAIN} (beyond it a released tendon's capstan \
                         gain bends the section further than the bend that caused it: no \
                         equilibrium near the commanded pose; docs/ROBOT.md, \"Ranges\"); \
                         lower friction_coefficient, tendon_pretension_n or n_joints, or \
                         raise joint_stiffness_nmm_per_rad",
                        four_figures(limit),
                        four_figures(self.tendon_pretension_n),
                        four_figures(gain),
                    ),
                ));
            }
        }
        let w = self.entry_wrap_rad;
        if !(w.is_finite() && (0.0..=std::f64::consts::PI).contains(&w)) {
            return Err(field_err("entry_wrap_rad", w, "0 ..= pi rad"));
        }
        positive("friction_presliding_mm", self.friction_presliding_mm, "mm")?;
        positive("pulley_radius_mm", self.pulley_radius_mm, "mm")?;
        let t = self.servo_travel_deg;
        if !(t.is_finite() && t > 0.0 && t <= 180.0) {
            return Err(field_err("servo_travel_deg", t, "(0, 180] deg"));
        }
        let b = self.backlash_deg;
        if !(b.is_finite() && (0.0..=20.0).contains(&b)) {
            return Err(field_err("backlash_deg", b, "0 ..= 20 deg"));
        }
        non_negative("lag_time_constant_s", self.lag_time_constant_s, "s")?;
        for (field, v) in [
            ("insertion_min_mm", self.insertion_min_mm),
            ("insertion_max_mm", self.insertion_max_mm),
            (
                "base_x_at_zero_insertion_mm",
                self.base_x_at_zero_insertion_mm,
            ),
        ] {
            if !(v.is_finite() && v.abs() <= MAX_LENGTH_MM) {
                return Err(field_err(
                    field,
                    v,
                    &bounded_length(&format!("-{MAX_LENGTH_MM:e} mm")),
                ));
            }
        }
        if self.insertion_max_mm <= self.insertion_min_mm {
            return Err(field_err(
                "insertion_max_mm",
                self.insertion_max_mm,
                &format!("> insertion_min_mm = {} mm", self.insertion_min_mm),
            ));
        }
        for (field, v) in [
            ("tracker_bias_rms_mm", self.tracker_bias_rms_mm),
            ("tracker_jitter_rms_mm", self.tracker_jitter_rms_mm),
        ] {
            if !(v.is_finite() && (0.0..=MAX_LENGTH_MM).contains(&v)) {
                return Err(field_err(field, v, &bounded_length("0 mm")));
            }
        }
        let tol = self.solver_tolerance_mm;
        if !(tol.is_finite() && tol > 0.0 && tol <= 1e-3) {
            return Err(field_err("solver_tolerance_mm", tol, "(0, 1e-3] mm"));
        }
        if !(1..=1000).contains(&self.solver_max_iterations) {
            return Err(field_err(
                "solver_max_iterations",
                self.solver_max_iterations,
                "1 ..= 1000",
            ));
        }
        self.constraint_tube
            .check(self.n_joints as f64 * self.joint_pitch_mm)?;
        let fx = self.effects;
        if fx.exact_tendon_path && !fx.tendon_elasticity && !fx.slack {
            // Rigid tendons that can also push cannot follow the exact chord
            // lengths of both sides of a pair at once: the tension is unbounded.
            return Err(field_err(
                "effects.exact_tendon_path",
                true,
                "false unless tendon_elasticity or slack is on (rigid bilateral tendons over-constrain the exact path)",
            ));
        }
        if fx.tendon_creep && !fx.tendon_elasticity && !fx.slack {
            // Creep differs from tendon to tendon; rigid tendons that can also
            // push cannot take up a length difference within a pair.
            return Err(field_err(
                "effects.tendon_creep",
                true,
                "false unless tendon_elasticity or slack is on (rigid bilateral tendons cannot take up creep)",
            ));
        }
        if fx.joint_friction && !fx.tendon_elasticity {
            // A sticking joint does not move with the tensions; rigid tendons
            // then fix the path length alone and the tensions are undetermined.
            return Err(field_err(
                "effects.joint_friction",
                true,
                "false unless tendon_elasticity is on (with rigid tendons a sticking joint leaves the tensions undetermined)",
            ));
        }
        Ok(())
    }
}

/// `v` to four significant figures, in exponent form when it is very large
/// or very small (a limit of 4.5e-13 printed with four decimals read as 0).
fn four_figures(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{:.4}", v)
    } else {
        format!("{:.3e}", v)
    }
}
