//! `biped export`: a model as a URDF (to view it, or use it elsewhere) or as MuJoCo's MJCF (to
//! compare its dynamics in a physics engine).

use crate::numbers::parse_assignment;
use anyhow::{Context, Result};
use biped::Model;
use biped::export::{mjcf, urdf};
use serde_json::json;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped export`.
#[derive(clap::Args)]
pub(crate) struct ExportArgs {
    /// A built-in robot (three_link, compass_gait, rabbit) or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// Write a URDF here (rooted at the stance foot's body).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Write a MuJoCo model of the pinned robot here.
    #[arg(long)]
    mjcf: Option<PathBuf>,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// Print one JSON object: each file written and what its joints' angles are in q.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &ExportArgs, out: &mut dyn Write) -> Result<()> {
    if args.urdf.is_none() && args.mjcf.is_none() {
        anyhow::bail!("nothing to write: give --urdf FILE, --mjcf FILE or both");
    }
    let model = Model::resolve(&args.model)?;
    let parameters = model.parameters(&args.params)?;
    let mut files = Vec::new();
    for (format, path, export) in [("urdf", &args.urdf, urdf as fn(&_, &_) -> _), ("mjcf", &args.mjcf, mjcf)] {
        let Some(path) = path else { continue };
        let exported = export(&model, &parameters)?;
        std::fs::write(path, &exported.text).with_context(|| format!("writing {}", path.display()))?;
        if !args.json {
            let joints: Vec<&str> = exported.joints.iter().map(|j| j.name.as_str()).collect();
            writeln!(out, "wrote {} ({format}; joints {})", path.display(), joints.join(", "))?;
        }
        files.push(json!({ "format": format, "out": path.display().to_string(), "joints": exported.joints }));
    }
    if args.json {
        writeln!(out, "{:#}", json!({ "model": model.name(), "coordinates": model.spec().coordinates, "files": files }))?;
    }
    Ok(())
}
