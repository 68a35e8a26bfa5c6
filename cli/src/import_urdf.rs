//! `biped import-urdf`: a planar URDF as a model file, re-rooted at the stance foot.

use anyhow::{Context, Result};
use biped::urdf::{ImportOptions, LinkPoint, import_urdf};
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped import-urdf`.
#[derive(clap::Args)]
pub(crate) struct ImportUrdfArgs {
    /// The URDF file.
    urdf: PathBuf,
    /// The pinned foot: a link, and optionally a point in its frame (LINK or LINK:x,y,z, m).
    #[arg(long, value_parser = LinkPoint::parse, allow_hyphen_values = true)]
    stance_foot: LinkPoint,
    /// The foot that strikes the ground (LINK or LINK:x,y,z).
    #[arg(long, value_parser = LinkPoint::parse, allow_hyphen_values = true)]
    swing_foot: LinkPoint,
    /// The link whose frame origin is the hip (default: the URDF's root link).
    #[arg(long)]
    hip: Option<String>,
    /// Link pairs that swap roles at impact, LEFT:RIGHT,... (default: paired by left_/right_
    /// or l_/r_ prefixes).
    #[arg(long, value_parser = parse_swap)]
    swap: Option<Swap>,
    /// Where to write the model file (default: print it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object: the model's name, coordinates, actuators, swap and notes (and the
    /// model file's text when there is no --out).
    #[arg(long)]
    json: bool,
}

#[derive(Clone)]
struct Swap(Vec<(String, String)>);

fn parse_swap(text: &str) -> Result<Swap, String> {
    text.split(',')
        .map(|pair| match pair.split_once(':') {
            Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() => Ok((a.trim().to_owned(), b.trim().to_owned())),
            _ => Err(format!("`{pair}`: expected LEFT:RIGHT link names")),
        })
        .collect::<Result<_, _>>()
        .map(Swap)
}

pub(crate) fn run(args: &ImportUrdfArgs, out: &mut dyn Write) -> Result<()> {
    let text = std::fs::read_to_string(&args.urdf).with_context(|| format!("reading {}", args.urdf.display()))?;
    let options = ImportOptions {
        stance_foot: args.stance_foot.clone(),
        swing_foot: args.swing_foot.clone(),
        hip: args.hip.clone(),
        swap: args.swap.clone().map(|s| s.0),
    };
    let imported = import_urdf(&text, &args.urdf.display().to_string(), &options)?;
    if let Some(path) = &args.out {
        std::fs::write(path, &imported.model_file).with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        let mut report = json!({
            "model": imported.name,
            "coordinates": imported.coordinates,
            "actuators": imported.actuators,
            "swap": imported.swap,
            "notes": imported.notes,
        });
        match &args.out {
            Some(path) => report["out"] = json!(path.display().to_string()),
            None => report["model_file"] = json!(imported.model_file),
        }
        writeln!(out, "{report:#}")?;
        return Ok(());
    }
    match &args.out {
        Some(path) => {
            writeln!(out, "wrote {} (model `{}`: coordinates {})", path.display(), imported.name, imported.coordinates.join(", "))?;
            writeln!(out, "actuators: {}", imported.actuators.join(", "))?;
        }
        None => write!(out, "{}", imported.model_file)?,
    }
    // Printed after the model file, the notes stay TOML comments.
    let prefix = if args.out.is_some() { "note" } else { "# note" };
    for note in &imported.notes {
        writeln!(out, "{prefix}: {note}")?;
    }
    Ok(())
}
