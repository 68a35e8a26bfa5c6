//! `cargo xtask`: regenerate the built-in models' code, check it is fresh, run benchmarks.

mod bench;
mod generate;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "cargo xtask", about = "Project automation for biped")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Regenerate `model/src/<robot>/generated.rs` for every model file in `model/robots/`.
    Gen {
        /// Compare instead of writing; fail if any generated file is stale.
        #[arg(long)]
        check: bool,
        /// Generate one model file (with --out) instead of the built-in ones.
        #[arg(long, requires = "out")]
        model: Option<PathBuf>,
        /// Where to write the code generated from --model.
        #[arg(long, requires = "model")]
        out: Option<PathBuf>,
    },
    /// Build the benchmarks in release mode and print median and minimum times.
    Bench {
        /// Print one JSON object on stdout (progress goes to stderr).
        #[arg(long)]
        json: bool,
        /// Count each benchmark's instructions a call under callgrind (valgrind) instead of
        /// timing it: the same on every run, where times on a shared machine are not.
        #[arg(long)]
        instructions: bool,
        /// The fewest calls counted per benchmark with --instructions (more for fast ones).
        #[arg(long, default_value_t = 10, requires = "instructions")]
        calls: usize,
        /// Run only benchmarks whose name contains this.
        filter: Option<String>,
    },
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Gen { check, model: Some(model), out: Some(out) } => generate::one(&model, &out, check),
        Command::Gen { check, .. } => generate::all(check),
        Command::Bench { json, instructions: false, filter, .. } => bench::run(json, filter.as_deref()),
        Command::Bench { json, instructions: true, filter, calls } => bench::instructions(json, filter.as_deref(), calls),
    }
}
