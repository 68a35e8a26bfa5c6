//! `biped`: the command-line front end of the toolkit, as a library so that tests can
//! run every command in-process and read what it prints.

mod analyze;
mod eval;
pub mod exit;
mod export;
mod gains_arg;
mod import_urdf;
mod limits_arg;
mod numbers;
mod optimize;
mod passive;
mod plot;
mod progress;
mod report;
mod robustness;
mod serve;
mod simulate;
mod terrain_arg;
mod walk;

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::io::Write;

#[derive(Parser)]
#[command(name = "biped", version, about = "Model, simulate and control planar walking robots")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the equations of motion at one state and print D, C, G, B, De, E2, ...
    Eval(eval::EvalArgs),
    /// Simulate the hybrid walking system from a state, or a gait's closed loop.
    Simulate(simulate::SimulateArgs),
    /// Zero dynamics, restricted and full-order Poincare maps of a gait.
    Analyze(analyze::AnalyzeArgs),
    /// Design the energy-optimal gait at a speed.
    Optimize(optimize::OptimizeArgs),
    /// Design, prove stable and simulate a gait; print a summary and write figures, an
    /// animation and a page that shows them.
    Walk(walk::WalkArgs),
    /// Redraw the figures from a gait file or a trajectory CSV.
    Plot(plot::PlotArgs),
    /// The passive robot walking down a slope: its gait, continuation in the slope, period
    /// doubling and the bifurcation diagram.
    Passive(passive::PassiveArgs),
    /// How large a disturbance a gait survives: the basin of attraction.
    Robustness(robustness::RobustnessArgs),
    /// A planar URDF as a model file, re-rooted at the stance foot.
    ImportUrdf(import_urdf::ImportUrdfArgs),
    /// A model as a URDF or a MuJoCo model (MJCF).
    Export(export::ExportArgs),
    /// A web app on this machine that re-designs the gait as a slider moves, and its JSON API.
    Serve(serve::ServeArgs),
}

/// The error and its causes, `outer: inner: ...`, each cause once: the library's errors already
/// name their source in their own message, which a plain `{:#}` would then repeat.
pub fn error_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if !message.ends_with(&text) {
            if !message.is_empty() {
                message.push_str(": ");
            }
            message.push_str(&text);
        }
    }
    message
}

/// Runs `biped` with `args` (the first is the program name), printing to `out`.
///
/// Argument errors (and `--help`) come back as a [`clap::Error`] inside the error.
pub fn run<I, T>(args: I, out: &mut dyn Write) -> anyhow::Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    match Cli::try_parse_from(args)?.command {
        Command::Eval(args) => eval::run(&args, out),
        Command::Simulate(args) => simulate::run(&args, out),
        Command::Analyze(args) => analyze::run(&args, out),
        Command::Optimize(args) => optimize::run(&args, out),
        Command::Walk(args) => walk::run(&args, out),
        Command::Plot(args) => plot::run(&args, out),
        Command::Passive(args) => passive::run(&args, out),
        Command::Robustness(args) => robustness::run(&args, out),
        Command::ImportUrdf(args) => import_urdf::run(&args, out),
        Command::Export(args) => export::run(&args, out),
        Command::Serve(args) => serve::run(&args, out),
    }
}
