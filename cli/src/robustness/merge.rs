//! `biped robustness merge`: joins the result files of a run computed in shards into the
//! outputs of the whole run, identical to an unsplit run's.

use super::units::analysis_of;
use super::{basin, model_error, push, rough};
use crate::report::Formats;
use anyhow::{Result, bail};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `biped robustness merge`.
#[derive(clap::Args)]
pub(crate) struct MergeArgs {
    /// The shards' result files (`*.jsonl`), or the folders that hold them.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The folder to write the joined result file and the run's outputs into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The figure's formats (a basin, pushes or rough-ground walks).
    #[command(flatten)]
    format: Formats,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// Prints an analysis's summary as text.
type PrintSummary = fn(&serde_json::Value, &mut dyn Write) -> Result<()>;

/// Each analysis's result file.
const RESULT_FILES: [&str; 4] = [basin::CELLS_FILE, push::UNITS_FILE, rough::UNITS_FILE, model_error::UNITS_FILE];

pub(crate) fn run(args: &MergeArgs, out: &mut dyn Write) -> Result<()> {
    let files: Vec<PathBuf> = args.files.iter().map(|f| result_file(f)).collect::<Result<_>>()?;
    let analysis = analysis_of(&files[0])?;
    let (summary, print): (_, PrintSummary) = match analysis.as_str() {
        "basin" => (basin::finish(&files, &args.out, args.format)?, basin::print_summary),
        "push" => (push::finish(&files, &args.out, args.format)?, push::print_summary),
        "mfpt" => (rough::finish(&files, &args.out, args.format)?, rough::print_summary),
        "model_error" => (model_error::finish(&files, &args.out)?, model_error::print_summary),
        other => bail!("{} holds a `{other}` run, which has no shards to merge", files[0].display()),
    };
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        print(&summary, out)?;
        writeln!(out, "merged {} files into {}", files.len(), args.out.display())?;
    }
    Ok(())
}

/// A result file, or the one result file in a folder.
fn result_file(path: &Path) -> Result<PathBuf> {
    if !path.is_dir() {
        return Ok(path.to_owned());
    }
    let found: Vec<PathBuf> = RESULT_FILES.iter().map(|name| path.join(name)).filter(|f| f.exists()).collect();
    match &found[..] {
        [one] => Ok(one.clone()),
        [] => bail!("{} holds no result file ({})", path.display(), RESULT_FILES.join(", ")),
        _ => bail!("{} holds the result files of several analyses; name the file", path.display()),
    }
}
