//! The command line. The only place that prints.

mod check;
mod compare;
mod eval;
mod look;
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
    /// Look development: progressive render with hot reload and a browser preview.
    Look(look::LookArgs),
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
    // Output piped into `head` ends the process quietly, as with other Unix tools, instead of
    // a failed print (Rust ignores SIGPIPE by default). Outputs are written atomically, so
    // nothing is left half-written by it.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default, before any other thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let command_line = std::env::args().collect::<Vec<_>>().join(" ");
    match guarded(&command_line, || run(cli.command)) {
        Ok(code) => code,
        Err(Escaped::Bug(message)) => {
            eprintln!("{message}");
            ExitCode::from(INTERNAL_ERROR)
        }
        Err(Escaped::OutOfMemory(message)) => {
            eprintln!("{message}");
            ExitCode::FAILURE
        }
    }
}

/// The exit code of an internal error (sysexits' EX_SOFTWARE), apart from bad input's 1.
const INTERNAL_ERROR: u8 = 70;

/// A panic that escaped a command, as its message.
#[derive(Debug, PartialEq)]
enum Escaped {
    /// A bug here or in a dependency.
    Bug(String),
    /// The system refused memory (a thread's stack, under a memory limit): the input is too
    /// big for this machine or limit, and nothing is wrong with the program.
    OutOfMemory(String),
}

/// Whether a panic's text is the system refusing memory or threads, as dependencies report it
/// (rayon starting its pool, `std::thread::spawn`): ENOMEM, or EAGAIN from `clone`.
fn is_out_of_memory(text: &str) -> bool {
    ["os error 12", "OutOfMemory", "out of memory", "Cannot allocate memory", "failed to spawn thread"].iter().any(|t| text.contains(t))
}

/// Runs `f`; a panic that escapes it (a bug here or in a dependency, such as the BVH builder)
/// becomes one message naming the command line, and so its input files, instead of a backtrace;
/// one that is the system refusing memory says so. With RUST_BACKTRACE set the standard report
/// is printed as well, for debugging.
fn guarded(command_line: &str, f: impl FnOnce() -> ExitCode) -> Result<ExitCode, Escaped> {
    let last = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let record = last.clone();
    let standard = std::panic::take_hook();
    let verbose = std::env::var_os("RUST_BACKTRACE").is_some();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let text = payload.downcast_ref::<shadecut::stack::OutOfResources>().map(|r| r.0.clone()).or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string())).or_else(|| payload.downcast_ref::<String>().cloned()).unwrap_or_else(|| "no message".into());
        let place = info.location().map_or(String::new(), |l| format!(" ({}:{})", l.file(), l.line()));
        // The last one: panics caught on purpose (a texture decoder's) come before.
        *record.lock().unwrap_or_else(|e| e.into_inner()) = format!("{text}{place}");
        if verbose {
            standard(info);
        }
    }));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    let _ = std::panic::take_hook();
    result.map_err(|payload| {
        let what = last.lock().unwrap_or_else(|e| e.into_inner()).clone();
        if payload.is::<shadecut::stack::OutOfResources>() || is_out_of_memory(&what) {
            return Escaped::OutOfMemory(format!("out of memory while running `{command_line}`: {what}\nThe system refused memory: free some, raise the process's limit (ulimit -v), or give a smaller input."));
        }
        Escaped::Bug(format!("internal error while running `{command_line}`: {what}\nThis is a bug in shadecut or a library it uses, not a problem with the input as such; please report it with the files named above."))
    })
}

fn run(command: Command) -> ExitCode {
    match command {
        Command::Check(args) => check::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Render(args) => render::run(args),
        Command::Look(args) => look::run(args),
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

/// Parses `--set NAME=VALUE` values: one number or three comma-separated numbers, finite in
/// binary32.
pub fn parse_set(text: &str) -> Result<(String, Vec<f32>), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("`--set {text}`: expected NAME=VALUE"))?;
    let numbers: Result<Vec<f32>, _> = value.split(',').map(|v| v.trim().parse::<f32>()).collect();
    let numbers = numbers.map_err(|_| format!("`--set {text}`: the value must be a number or three numbers separated by commas"))?;
    if numbers.len() != 1 && numbers.len() != 3 {
        return Err(format!("`--set {text}`: give one number or three"));
    }
    // As in scenes: `--set Kd=nan` and `--set exponent=1e39` (infinite in binary32) were taken.
    if let Some((word, _)) = value.split(',').zip(&numbers).find(|(_, x)| !x.is_finite()) {
        let word = word.trim();
        let why = if word.trim_start_matches(['+', '-']).chars().next().is_some_and(|c| c.is_ascii_digit() || c == '.') { " (it overflows binary32 to infinity: the largest is 3.4028235e38)" } else { "" };
        return Err(format!("`--set {text}`: {word} is not finite{why}; a parameter must be a finite number"));
    }
    Ok((name.trim().to_string(), numbers))
}

/// Checks `--threshold` and `--floor` of `compare` and `sweep`: a NaN threshold counted every
/// pixel as off, a negative floor took relative errors over black reference pixels (infinite),
/// and both were accepted without a word.
pub fn check_metric_flags(threshold: f64, floor: f32) -> Result<(), String> {
    if !(threshold >= 0.0 && threshold.is_finite()) {
        return Err(format!("--threshold {threshold}: the relative error above which a pixel counts as off must be a finite number >= 0"));
    }
    if !(floor >= 0.0 && floor.is_finite()) {
        return Err(format!("--floor {floor}: the reference luminance below which a pixel's relative error is not taken must be a finite number >= 0"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `guarded` sets the process's one panic hook (the command line calls it once per
    /// process); tests that call it on two threads at once would swap each other's hooks and
    /// messages, so they take turns.
    static ONE_HOOK: std::sync::Mutex<()> = std::sync::Mutex::new(());

    #[test]
    fn an_escaping_panic_becomes_one_message_naming_the_command_line() {
        let _turn = ONE_HOOK.lock().unwrap_or_else(|e| e.into_inner());
        let result = guarded("shadecut render bad.toml", || panic!("index out of bounds: the len is 175 but the index is {}", 262));
        let Err(Escaped::Bug(message)) = result else { panic!("the panic is caught as a bug: {result:?}") };
        assert!(message.starts_with("internal error while running `shadecut render bad.toml`: index out of bounds: the len is 175 but the index is 262 (src/cli/mod.rs:"), "{message}");
        assert!(!message.contains("panicked"), "{message}");
        // A run that does not panic passes its exit code through.
        assert_eq!(guarded("shadecut check x.sl", || ExitCode::from(3)), Ok(ExitCode::from(3)));
    }

    #[test]
    fn memory_the_system_refused_is_not_called_a_bug() {
        let _turn = ONE_HOOK.lock().unwrap_or_else(|e| e.into_inner());
        let refused = guarded("shadecut check x.sl", || std::panic::panic_any(shadecut::stack::OutOfResources("cannot start a thread".into())));
        let Err(Escaped::OutOfMemory(message)) = refused else { panic!("{refused:?}") };
        assert!(message.starts_with("out of memory while running `shadecut check x.sl`: cannot start a thread") && !message.contains("bug"), "{message}");
        let pool = guarded("shadecut render a.toml", || panic!("The global thread pool has not been initialized.: ThreadPoolBuildError {{ kind: IOError(Os {{ code: 12, kind: OutOfMemory, message: \"Cannot allocate memory\" }}) }}"));
        assert!(matches!(pool, Err(Escaped::OutOfMemory(_))), "{pool:?}");
    }
}
