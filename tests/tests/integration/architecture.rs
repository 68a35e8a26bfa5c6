//! The architecture invariants of ARCHITECTURE.md, enforced: which crate may depend on which,
//! and which may touch files or draw.

use biped_tests::workspace_root;
use std::collections::BTreeSet;

/// The `[dependencies]` of the crate in `dir` (build and dev dependencies are not its API).
fn dependencies(dir: &str) -> BTreeSet<String> {
    let path = workspace_root().join(dir).join("Cargo.toml");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let manifest: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    manifest.get("dependencies").and_then(|d| d.as_table()).map(|d| d.keys().cloned().collect()).unwrap_or_default()
}

/// Every `.rs` file under `dir`, with its text.
fn sources(dir: &str) -> Vec<(String, String)> {
    fn walk(path: &std::path::Path, out: &mut Vec<(String, String)>) {
        for entry in std::fs::read_dir(path).into_iter().flatten().flatten() {
            let p = entry.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push((p.display().to_string(), std::fs::read_to_string(&p).unwrap_or_default()));
            }
        }
    }
    let mut out = Vec::new();
    walk(&workspace_root().join(dir).join("src"), &mut out);
    assert!(!out.is_empty(), "no sources under {dir}");
    out
}

fn assert_none(dir: &str, forbidden: &[&str]) {
    let deps = dependencies(dir);
    let found: Vec<&&str> = forbidden.iter().filter(|f| deps.contains(**f)).collect();
    assert!(found.is_empty(), "{dir} must not depend on {found:?} (it depends on {deps:?})");
}

#[test]
fn each_crate_depends_only_on_what_its_layer_may() {
    let drawing = ["plotters", "png", "gif", "base64"];
    let front = ["biped", "biped-cli", "anyhow", "clap"];
    // codegen knows nothing of the runtime, of any robot or of the front ends.
    assert_none("codegen", &["biped-runtime", "biped-model"]);
    assert_none("codegen", &front);
    // The runtime knows nothing of code generation or of any robot, and stays lean.
    assert_none("runtime", &["biped-codegen", "biped-model", "syn", "quote", "proc-macro2", "prettyplease", "toml", "serde", "serde_json"]);
    assert_none("runtime", &front);
    assert_none("runtime", &drawing);
    // The generated code needs only the runtime, nalgebra and libm.
    let model: BTreeSet<String> = dependencies("model");
    let allowed: BTreeSet<String> = ["biped-runtime", "nalgebra", "libm", "thiserror"].into_iter().map(String::from).collect();
    assert!(model.is_subset(&allowed), "model depends on {:?} beyond {allowed:?}", model.difference(&allowed).collect::<Vec<_>>());
    // The library reads files but neither draws nor parses command lines.
    assert_none("biped", &["biped-cli", "anyhow", "clap"]);
    assert_none("biped", &drawing);
    // The web app is a front end beside the command line, on the library: it neither parses
    // command lines nor draws (the page draws), and nothing below it knows of HTTP.
    assert_none("server", &["biped-cli", "anyhow", "clap"]);
    assert_none("server", &drawing);
    for below in ["codegen", "runtime", "model", "biped"] {
        assert_none(below, &["biped-server", "axum", "tokio"]);
    }
}

#[test]
fn only_the_front_ends_touch_files_and_only_the_cli_draws() {
    for dir in ["codegen", "runtime", "model"] {
        for (file, text) in sources(dir) {
            for needle in ["std::fs", "File::open", "File::create", "anyhow", "plotters"] {
                assert!(!text.contains(needle), "{file} uses `{needle}`: only biped, cli, xtask and tests do file I/O");
            }
        }
    }
    for (file, text) in sources("biped") {
        for needle in ["plotters", "anyhow", "clap"] {
            assert!(!text.contains(needle), "{file} uses `{needle}`");
        }
    }
}
