//! The command line. The only place that prints.

mod check;
mod compare;
mod eval;
mod merge;
mod outputs;
mod render;
mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "shadecut", version, about = "Shading-language compiler with automatic interval bounds")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compile a shader; print its diagnostics, or what `--emit` asks for.
    Check(check::CheckArgs),
    /// Evaluate a shader on JSON Lines inputs read from stdin.
    Eval(eval::EvalArgs),
    /// Render a scene file to OpenEXR (and a PNG preview).
    Render(render::RenderArgs),
    /// Join crops rendered with `render --crop` into one image.
    Merge(merge::MergeArgs),
    /// Error metrics of a render against a reference render.
    Compare(compare::CompareArgs),
    /// Lightcuts at several error thresholds and brute: render time against image error.
    Sweep(sweep::SweepArgs),
}

/// Starts the render worker pool for `--threads` (default: one per core). A count above the
/// number of cores is capped to it, with a warning: the tiles are CPU-bound, so more threads
/// only add scheduling (100,000 threads on 2 cores took the load average past 900). Images do
/// not depend on the thread count.
fn start_threads(requested: Option<usize>) -> Result<(), String> {
    let Some(t) = requested else { return Ok(()) };
    if t == 0 {
        return Err("--threads must be at least 1".into());
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let t = if t > cores {
        eprintln!("warning: --threads {t} is more than this machine's {cores} cores; using {cores}");
        cores
    } else {
        t
    };
    rayon::ThreadPoolBuilder::new().num_threads(t).build_global().map_err(|e| format!("cannot start {t} threads: {e}"))
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => check::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Render(args) => render::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Sweep(args) => sweep::run(args),
    }
}

/// Whether stderr is a terminal (colour diagnostics only there).
pub fn stderr_is_terminal() -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal()
}

/// Parses `--set NAME=VALUE` values: one number or three comma-separated numbers.
pub fn parse_set(text: &str) -> Result<(String, Vec<f32>), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("`--set {text}`: expected NAME=VALUE"))?;
    let numbers: Result<Vec<f32>, _> = value.split(',').map(|v| v.trim().parse::<f32>()).collect();
    let numbers = numbers.map_err(|_| format!("`--set {text}`: the value must be a number or three numbers separated by commas"))?;
    if numbers.len() != 1 && numbers.len() != 3 {
        return Err(format!("`--set {text}`: give one number or three"));
    }
    Ok((name.trim().to_string(), numbers))
}
