//! `cargo xtask gen`: model files to checked-in generated code.

use anyhow::{Context, Result, bail};
use std::fs;
use std::path::{Path, PathBuf};

/// The workspace root (xtask lives one level below it).
pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask is inside the workspace").to_path_buf()
}

/// Every built-in model file with the generated file it owns.
fn built_in_models() -> Result<Vec<(PathBuf, PathBuf)>> {
    let root = root();
    let mut models = Vec::new();
    for entry in fs::read_dir(root.join("model/robots")).context("reading model/robots")? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "toml") {
            let stem = path.file_stem().and_then(|s| s.to_str()).context("model file name")?.to_owned();
            models.push((path, root.join("model/src").join(stem).join("generated.rs")));
        }
    }
    models.sort();
    Ok(models)
}

fn render(model: &Path) -> Result<String> {
    let text = fs::read_to_string(model).with_context(|| format!("reading {}", model.display()))?;
    let label = model.strip_prefix(root()).unwrap_or(model).display().to_string();
    let generated = biped_codegen::generate_with_header(&text, &label, biped_codegen::XTASK_REGENERATE)?;
    Ok(generated.source)
}

/// Writes (or, with `check`, compares) one generated file.
fn update(model: &Path, out: &Path, check: bool) -> Result<bool> {
    let fresh = render(model)?;
    let current = fs::read_to_string(out).unwrap_or_default();
    if current == fresh {
        return Ok(true);
    }
    if check {
        eprintln!("{} is stale: run `cargo xtask gen`", out.display());
        return Ok(false);
    }
    if let Some(dir) = out.parent() {
        fs::create_dir_all(dir)?;
    }
    fs::write(out, fresh).with_context(|| format!("writing {}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(true)
}

pub(crate) fn all(check: bool) -> Result<()> {
    let mut stale = 0;
    for (model, out) in built_in_models()? {
        if !update(&model, &out, check)? {
            stale += 1;
        }
    }
    if stale > 0 {
        bail!("{stale} generated file(s) are stale: run `cargo xtask gen`");
    }
    Ok(())
}

pub(crate) fn one(model: &Path, out: &Path, check: bool) -> Result<()> {
    if !update(model, out, check)? {
        bail!("{} is stale: run `cargo xtask gen --model {} --out {}`", out.display(), model.display(), out.display());
    }
    Ok(())
}
