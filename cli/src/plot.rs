//! `biped plot`: redraw the figures from saved results, a gait file (re-analyzed and
//! re-simulated) or a trajectory CSV (drawn as it is).

use crate::gains_arg::GainArgs;
use crate::limits_arg::LimitArgs;
use crate::numbers::parse_assignment;
use crate::report::{Record, Skeleton, write_figures};
use crate::walk::{WalkArgs, run as walk};
use anyhow::{Context, Result, bail};
use biped::{GaitFile, Model};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped plot`.
#[derive(clap::Args)]
pub(crate) struct PlotArgs {
    /// A built-in robot or a path to a model file; the gait file's robot by default (for
    /// --csv, three_link).
    #[arg(long)]
    model: Option<String>,
    /// A gait file: analyze it, simulate it and draw everything `biped walk` draws.
    #[arg(long, conflicts_with = "csv")]
    gait: Option<PathBuf>,
    /// A trajectory CSV written by `biped walk` or `biped simulate --csv`: draw the time
    /// series, the phase portrait, the stick figures and the animation.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Steps to simulate a gait for.
    #[arg(long, default_value_t = 20)]
    steps: usize,
    /// Perturbation of a gait's start (see `biped walk`).
    #[arg(long, allow_hyphen_values = true)]
    perturb: Option<String>,
    #[command(flatten)]
    gains: GainArgs,
    /// Friction coefficient (drawn as the limit of the friction ratio).
    #[arg(long, default_value_t = biped_runtime::DEFAULT_FRICTION)]
    mu: f64,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// Ground slope (rad, positive downhill): the gait's own by default; for --csv, the
    /// slope the trajectory was simulated on (0 by default), for drawing the ground.
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// The folder to write into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    #[command(flatten)]
    format: crate::report::Formats,
}

pub(crate) fn run(args: &PlotArgs, out: &mut dyn Write) -> Result<()> {
    match (&args.gait, &args.csv) {
        (Some(gait), None) => walk(
            &WalkArgs {
                model: match &args.model {
                    Some(model) => model.clone(),
                    None => model_of_gait(gait)?,
                },
                speed: None,
                problem: None,
                gait: Some(gait.clone()),
                init: None,
                // A redraw draws what the file holds, stable or not.
                allow_unstable: true,
                steps: args.steps,
                perturb: args.perturb.clone(),
                gains: args.gains.clone(),
                limits: LimitArgs::default(),
                mu: Some(args.mu),
                params: args.params.clone(),
                slope: args.slope,
                terrain: None,
                out: args.out.clone(),
                robustness: false,
                format: args.format,
                json: false,
            },
            out,
        ),
        (None, Some(csv)) => {
            let model = Model::resolve(args.model.as_deref().unwrap_or("three_link"))?;
            let parameters = model.parameters(&args.params)?;
            let skeleton = Skeleton::new(&model, &parameters)?;
            let text = std::fs::read_to_string(csv).with_context(|| format!("reading {}", csv.display()))?;
            let mut record = Record::from_csv(
                &text,
                model.name(),
                &model.spec().coordinates,
                &skeleton,
                model.unactuated_coordinate()?.unwrap_or(0),
                args.mu,
            )
            .with_context(|| {
                let given = if args.model.is_some() { "the model given" } else { "the default model three_link" };
                format!(
                    "reading {} as a trajectory of {given} (`{}`); pass --model for the robot it was simulated with",
                    csv.display(),
                    model.name()
                )
            })?;
            record.actuators = model.spec().actuators.iter().map(|a| a.name.clone()).collect();
            record.slope = args.slope.unwrap_or(0.0);
            let (t0, t1) = (record.rows[0].t, record.rows[record.rows.len() - 1].t);
            let table = vec![
                ("samples".to_owned(), record.rows.len().to_string()),
                ("time".to_owned(), format!("{t0:.3} s to {t1:.3} s")),
                ("steps".to_owned(), record.steps.len().to_string()),
            ];
            let title = format!("biped plot: {} from {}", record.model, csv.display());
            let written = write_figures(
                &args.out,
                &record,
                &skeleton,
                (&title, "figures redrawn from a saved trajectory", &table),
                &[],
                args.format,
            )?;
            writeln!(out, "wrote {} files into {}: {}", written.files.len(), args.out.display(), written.files.join(", "))?;
            Ok(())
        }
        _ => bail!("give --gait FILE or --csv FILE"),
    }
}

/// The model a gait file names, when it is a built-in robot; else an error asking for --model.
fn model_of_gait(path: &std::path::Path) -> Result<String> {
    let file = GaitFile::read(path)?;
    if Model::built_in(&file.model).is_some() {
        return Ok(file.model);
    }
    bail!(
        "{} is a gait of `{}`, which is not a built-in robot: pass --model with its model file (--model path/to/{}.toml)",
        path.display(),
        file.model,
        file.model
    )
}
