use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use tendon_ik::control::{
    ColumnMap, FeedbackConfig, Reference, ShapeParams, TRAJECTORY_NAMES, TrackingConfig,
    Trajectory, check_robot_columns, track_cc, track_learned,
};
use tendon_ik::fsutil::{is_stdio, refuse_output_naming_input};
use tendon_ik::report::figures::tracking_svg;

use super::common::{RobotArgs, summary};
use tendon_ik::learn::model::IkModel;

const TRAJECTORY_HELP: &str = "\
What the tip follows, in the y-z plane at x = 45 mm, centred where the paper's circle is:
  circle        the paper's 60 mm circle, counter-clockwise (+y toward +z) [default]
  circle-cw     the same circle clockwise
  figure-eight  y = R sin(2 pi t/T), z = (R/2) sin(4 pi t/T): crosses at the centre
  lines         back and forth through the centre: along y to +R and -R in the first
                half lap, along z in the second, at constant speed
  spiral        out from the centre to R and back in, --turns turns per lap
or a CSV file with the header t_s,x_mm,y_mm,z_mm (time-ordered, seconds and mm; one
lap is its first to last time, followed by linear interpolation; `-` is standard
input; to read a file named like a shape, write ./NAME)";

#[derive(Debug, clap::Args)]
pub struct TrackArgs {
    /// A learned model file from `train` (inputs x_mm,y_mm,z_mm; outputs right,left,
    /// or other names given --tip-columns / --command-columns);
    /// without it the constant-curvature baseline (CC-IK) drives the servos.
    #[arg(long)]
    model: Option<PathBuf>,
    #[arg(long, value_name = "NAME|FILE", default_value = "circle", long_help = TRAJECTORY_HELP)]
    trajectory: String,
    /// Time for one lap of a named trajectory, s [default: the paper's 10.005 s
    /// (0.628 rad/s); the spiral 10.005 s per turn]
    #[arg(long, allow_negative_numbers = true)]
    period_s: Option<f64>,
    /// Size of a named trajectory, mm: the circle's and spiral's radius, the
    /// figure eight's half width, the lines' half length
    #[arg(long, allow_negative_numbers = true, default_value_t = 30.0)]
    radius_mm: f64,
    /// Spiral: turns per lap (half of them out, half back in)
    #[arg(long, allow_negative_numbers = true, default_value_t = 2.0)]
    turns: f64,
    /// Write one row per scored control step (CSV: t_s, x_ref_mm..z_ref_mm, the
    /// applied right,left,insertion_mm, the measured x_mm..z_mm, the true
    /// x_true_mm..z_true_mm); `-` is standard output
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Draw the reference and the tracked tip (measured and true) in the y-z
    /// plane as an SVG file (written whole or not at all)
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// The model's input columns that are the robot's tip x,y,z, in that order
    /// (for a model trained on columns not named as `collect` names them)
    #[arg(long, value_name = "X,Y,Z", value_delimiter = ',', requires = "model")]
    tip_columns: Option<Vec<String>>,
    /// The model's output columns that are the robot's right,left servo, in that order
    #[arg(
        long,
        value_name = "RIGHT,LEFT",
        value_delimiter = ',',
        requires = "model"
    )]
    command_columns: Option<Vec<String>>,
    /// Laps run and not scored before the scored ones
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::count, default_value_t = 1)]
    warmup_laps: usize,
    /// Close the loop: PI correction of the IK target on the measured tip error.
    #[arg(long)]
    closed_loop: bool,
    /// Closed loop: proportional gain (mm of target shift per mm of error).
    #[arg(long, allow_negative_numbers = true, requires = "closed_loop")]
    kp: Option<f64>,
    /// Closed loop: integral gain, 1/s.
    #[arg(long, allow_negative_numbers = true, requires = "closed_loop")]
    ki: Option<f64>,
    /// Print one JSON object instead of a line of text.
    #[arg(long)]
    json: bool,
    /// Seeds the tracker session.
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::seed, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    robot: RobotArgs,
    /// Laps scored after the warm-up lap.
    #[arg(long, allow_negative_numbers = true, value_parser = super::numbers::positive, default_value_t = 3)]
    laps: usize,
    /// The robot's state over runs (as `collect --state`): resumed from FILE
    /// when it exists, replaced by the state the run leaves.
    #[arg(long, value_name = "FILE")]
    state: Option<PathBuf>,
}

pub fn run(args: TrackArgs) -> anyhow::Result<ExitCode> {
    let model = args.robot.model()?;
    if args.laps == 0 {
        anyhow::bail!("--laps must be at least 1");
    }
    for out in args.out.iter().chain(&args.plot) {
        let mut inputs: Vec<&std::path::Path> = Vec::new();
        if !TRAJECTORY_NAMES.contains(&args.trajectory.as_str()) {
            inputs.push(std::path::Path::new(&args.trajectory));
        }
        inputs.extend(args.model.as_deref());
        inputs.extend(args.robot.robot.as_deref());
        inputs.extend(args.state.as_deref());
        refuse_output_naming_input(out, &inputs)?;
    }
    let outputs: Vec<&std::path::Path> = args
        .out
        .iter()
        .chain(&args.plot)
        .chain(&args.state)
        .map(PathBuf::as_path)
        .collect();
    super::common::check_outputs(&outputs)?;
    let cfg = TrackingConfig {
        laps: args.laps,
        warmup_laps: args.warmup_laps,
        ..TrackingConfig::default()
    };
    let shape = ShapeParams {
        period_s: args.period_s,
        radius_mm: args.radius_mm,
        turns: args.turns,
    };
    let reference = match Trajectory::named(&args.trajectory, &shape) {
        Some(t) => t?,
        None => {
            let path = std::path::Path::new(&args.trajectory);
            if !is_stdio(path) && !path.exists() {
                anyhow::bail!(
                    "--trajectory {}: not a trajectory name ({}) nor an existing file",
                    args.trajectory,
                    TRAJECTORY_NAMES.join(", ")
                );
            }
            Trajectory::from_csv(path)
                .with_context(|| format!("--trajectory {}", args.trajectory))?
        }
    };
    // Outside a named shape these flags would be silently unused.
    if matches!(reference, Trajectory::File(_))
        && (args.period_s.is_some() || args.radius_mm != 30.0 || args.turns != 2.0)
    {
        anyhow::bail!(
            "--period-s, --radius-mm and --turns shape a named trajectory; {} is a file",
            args.trajectory
        );
    }
    // A learned model, and the map of its columns onto the robot's.
    let learned = match &args.model {
        Some(path) => {
            let m = IkModel::load(path)?;
            let map = if args.tip_columns.is_some() || args.command_columns.is_some() {
                let map = ColumnMap::for_model(
                    &m,
                    args.tip_columns.as_deref(),
                    args.command_columns.as_deref(),
                )
                .with_context(|| {
                    format!("{}: mapping its columns onto the robot", path.display())
                })?;
                Some(map)
            } else {
                check_robot_columns(&m).map_err(|e| {
                    anyhow::anyhow!(
                        "{}: {e} (map other names with --tip-columns and --command-columns)",
                        path.display()
                    )
                })?;
                None
            };
            Some((m, map))
        }
        None => None,
    };
    let ik_name = learned.as_ref().map_or("cc", |(m, _)| m.kind()).to_string();
    let feedback = args.closed_loop.then(|| {
        let d = FeedbackConfig::default();
        FeedbackConfig {
            kp: args.kp.unwrap_or(d.kp),
            ki_per_s: args.ki.unwrap_or(d.ki_per_s),
            ..d
        }
    });
    let mut state = super::collect::initial_state(&model, args.seed, args.state.as_deref())?;
    if let Some(fb) = &feedback {
        fb.check().map_err(anyhow::Error::msg)?;
    }
    let res = match &learned {
        Some((m, map)) => track_learned(&model, m, *map, &reference, &cfg, &mut state, feedback),
        None => track_cc(&model, &reference, &cfg, &mut state, feedback),
    }
    .context("tracking run failed")?;
    let max_error_mm = res.max_error_mm();
    let max_error_true_mm = res.max_error_true_mm();
    if !(res.rmse_mm.is_finite() && max_error_mm.is_finite() && max_error_true_mm.is_finite()) {
        let far_mm = reference_reach_mm(&reference);
        match &learned {
            Some(_) => anyhow::bail!(
                "tracking gave a non-finite tip error: the model's commands are not finite"
            ),
            None => anyhow::bail!(
                "tracking gave a non-finite tip error: the reference reaches {far_mm:e} mm from the origin, too far for its distance to the tip to be a number; give a reference within the robot's reach"
            ),
        }
    }
    let table = args.out.as_ref().map(|_| res.to_table("track"));
    let state_text = match &args.state {
        Some(path) => Some(state.saved().to_text(path)?),
        None => None,
    };
    let svg = match &args.plot {
        Some(_) => {
            let name = match &args.model {
                Some(_) => ik_name.clone(),
                None => "CC-IK".to_string(),
            };
            let title = format!("{name} on {}", args.trajectory);
            Some(tracking_svg(&title, &[(title.as_str(), &res)])?)
        }
        None => None,
    };
    // The run's table streams into its file; the state and the figure are
    // small texts.
    let mut csv = |w: &mut dyn std::io::Write| match &table {
        Some(t) => tendon_ik::dataset::io::write_csv_to(w, &t.columns, &t.data),
        None => Ok(()),
    };
    let (state_bytes, svg_bytes) = (
        state_text.as_deref().unwrap_or(""),
        svg.as_deref().unwrap_or(""),
    );
    let mut state_fill = |w: &mut dyn std::io::Write| w.write_all(state_bytes.as_bytes());
    let mut svg_fill = |w: &mut dyn std::io::Write| w.write_all(svg_bytes.as_bytes());
    let mut files: Vec<(&std::path::Path, tendon_ik::fsutil::Fill<'_>)> = Vec::new();
    if let Some(p) = &args.out {
        files.push((p, &mut csv));
    }
    if let Some(p) = &args.state {
        files.push((p, &mut state_fill));
    }
    if let Some(p) = &args.plot {
        files.push((p, &mut svg_fill));
    }
    tendon_ik::fsutil::write_together_with(&mut files)?;
    let effects_on = model.effects().on();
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
            "trajectory": args.trajectory,
            "period_s": reference.period_s(),
            "max_error_mm": max_error_mm,
            "max_error_true_mm": max_error_true_mm,
            "clamped_commands": res.clamped_steps,
            "unreachable_steps": res.unreachable_steps,
            "out": args.out.as_ref().map(|p| p.display().to_string()),
            "plot": args.plot.as_ref().map(|p| p.display().to_string()),
        });
        let text = tendon_ik::dataset::json::to_string(&obj)?;
        print_summary(&args.out, format_args!("{text}"))?;
    } else {
        print_summary(
            &args.out,
            format_args!(
                "track {}{}: RMSE {:.3} mm measured, {:.3} mm true, max {:.3} / {:.3} mm, on {} over {} laps ({} samples, {} clamped; effects on: {})",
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
                max_error_mm,
                max_error_true_mm,
                args.trajectory,
                cfg.laps,
                res.t_s.len(),
                res.clamped_steps,
                effects_on.join(", ")
            ),
        )?;
        if res.unreachable_steps > 0 {
            print_summary(
                &args.out,
                format_args!(
                    "  {} of {} scored steps ask for a tip beyond the constant-curvature model's reach \
                     (servo travel +-{} deg, stage {:?} mm): no command reaches them",
                    res.unreachable_steps,
                    res.t_s.len(),
                    model.servo_travel_deg(),
                    model.insertion_range_mm()
                ),
            )?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The summary goes to stdout unless `--out` does.
fn print_summary(out: &Option<PathBuf>, line: std::fmt::Arguments) -> std::io::Result<()> {
    match out {
        Some(p) => summary(p, line),
        None => outln!("{line}"),
    }
}

/// The largest coordinate the reference reaches, in mm, over one lap sampled
/// finely.
fn reference_reach_mm(reference: &impl Reference) -> f64 {
    (0..=1000)
        .map(|i| reference.target(reference.period_s() * i as f64 / 1000.0))
        .flat_map(|p| p.map(f64::abs))
        .fold(0.0, f64::max)
}
