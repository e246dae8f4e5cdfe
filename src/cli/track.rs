use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use tendon_ik::control::{Circle, FeedbackConfig, PiFeedback, TrackingConfig, track, track_with};
use tendon_ik::dataset::collect::{SERVO_COLUMNS, TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS};
use tendon_ik::kinematics::cc::CcIk;
use tendon_ik::learn::Regressor;
use tendon_ik::learn::model::IkModel;
use tendon_ik::robot::{EFFECT_NAMES, Effects, RobotModel, RobotParams};

#[derive(Debug, clap::Args)]
pub struct TrackArgs {
    /// A learned model file from `train` (inputs x_mm,y_mm,z_mm; outputs right,left);
    /// without it the constant-curvature baseline (CC-IK) drives the servos.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Close the loop: PI correction of the IK target on the measured tip error.
    #[arg(long)]
    closed_loop: bool,
    /// Closed loop: proportional gain (mm of target shift per mm of error).
    #[arg(long, requires = "closed_loop")]
    kp: Option<f64>,
    /// Closed loop: integral gain, 1/s.
    #[arg(long, requires = "closed_loop")]
    ki: Option<f64>,
    /// Print one JSON object instead of a line of text.
    #[arg(long)]
    json: bool,
    /// Seeds the tracker session.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Robot description (TOML); the paper's robot when absent.
    #[arg(long)]
    robot: Option<PathBuf>,
    /// Laps scored after the warm-up lap.
    #[arg(long, default_value_t = 3)]
    laps: usize,
    /// Switch an effect off (repeatable): exact_tendon_path, friction, tendon_elasticity, slack, backlash, lag, tracker_noise.
    #[arg(long, value_name = "EFFECT")]
    disable: Vec<String>,
    /// Switch every effect off except these (repeatable).
    #[arg(long, value_name = "EFFECT", conflicts_with = "disable")]
    only: Vec<String>,
}

pub fn run(args: TrackArgs) -> anyhow::Result<ExitCode> {
    let base = match &args.robot {
        Some(p) => RobotModel::from_toml_file(p)?,
        None => RobotModel::new(RobotParams::default())?,
    };
    let mut fx = if args.only.is_empty() {
        base.effects()
    } else {
        Effects::none()
    };
    for name in &args.disable {
        fx.set(name, false)?;
    }
    for name in &args.only {
        fx.set(name, true)?;
    }
    let model = base.with_effects(fx)?;
    if args.laps == 0 {
        anyhow::bail!("--laps must be at least 1");
    }
    let cfg = TrackingConfig {
        laps: args.laps,
        ..TrackingConfig::default()
    };
    let reference = Circle::paper();
    let cc;
    let learned;
    let (ik, ik_name): (&dyn Regressor, String) = match &args.model {
        Some(path) => {
            learned = IkModel::load(path)?;
            // The robot takes the servos in this order and the tip in the
            // tracker's axes: a model whose columns are merely three and two
            // (`--outputs left,right`, say) would drive it mirrored.
            let (inputs, outputs) = (learned.input_columns(), learned.output_columns());
            let tip_ok = [TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS]
                .iter()
                .any(|t| inputs == t);
            if !tip_ok || *outputs != SERVO_COLUMNS {
                anyhow::bail!(
                    "{}: tracking needs a model from the tip ({} or {}) to the servos ({}); this one maps {} -> {}",
                    path.display(),
                    TIP_MEASURED_COLUMNS.join(","),
                    TIP_TRUE_COLUMNS.join(","),
                    SERVO_COLUMNS.join(","),
                    inputs.join(","),
                    outputs.join(",")
                );
            }
            (&learned, learned.kind().to_string())
        }
        None => {
            cc = CcIk::new(&model);
            (&cc, "cc".to_string())
        }
    };
    let feedback = args.closed_loop.then(|| {
        let d = FeedbackConfig::default();
        FeedbackConfig {
            kp: args.kp.unwrap_or(d.kp),
            ki_per_s: args.ki.unwrap_or(d.ki_per_s),
            ..d
        }
    });
    let res = match feedback {
        Some(fb) => {
            fb.check().map_err(anyhow::Error::msg)?;
            track_with(
                &model,
                ik,
                &reference,
                &cfg,
                args.seed,
                &mut PiFeedback::new(fb, cfg.dt_s),
            )
        }
        None => track(&model, ik, &reference, &cfg, args.seed),
    }
    .context("tracking run failed")?;
    let effects_on: Vec<&str> = EFFECT_NAMES
        .iter()
        .copied()
        .filter(|n| {
            let mut probe = fx;
            probe.set(n, false).is_ok() && probe != fx
        })
        .collect();
    if args.json {
        let obj = serde_json::json!({
            "ik": ik_name,
            "closed_loop": feedback,
            "seed": args.seed,
            "laps": cfg.laps,
            "warmup_laps": cfg.warmup_laps,
            "dt_s": cfg.dt_s,
            "samples": res.t_s.len(),
            "tracking_rmse_mm": res.rmse_mm,
            "tracking_rmse_true_mm": res.rmse_true_mm,
            "clamped_steps": res.clamped_steps,
            "effects_on": effects_on,
        });
        outln!("{obj}")?;
    } else {
        outln!(
            "track {}{}: RMSE {:.3} mm measured, {:.3} mm true, over {} laps ({} samples, {} clamped; effects on: {})",
            match &args.model {
                Some(path) => format!("--model {} ({ik_name})", path.display()),
                None => "CC-IK".to_string(),
            },
            if feedback.is_some() {
                " closed loop"
            } else {
                ""
            },
            res.rmse_mm,
            res.rmse_true_mm,
            cfg.laps,
            res.t_s.len(),
            res.clamped_steps,
            effects_on.join(", ")
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
