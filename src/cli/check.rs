//! `shadecut check FILE [--emit ast|ssa|s2|s3] [--stats] [--bench]`: exit 0 when the shader
//! compiles, 1 with diagnostics on stderr when it does not. `--stats` JIT-compiles all three
//! variants and prints each one's compile time and code size; `--bench` prints one JSON line
//! per variant with its compile time and nanoseconds per evaluation ([`shadecut::jit::bench`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use shadecut::compile;
use shadecut::ir::print;
use shadecut::abi::Variant;
use shadecut::lift;

#[derive(Clone, Copy, ValueEnum)]
pub enum Emit {
    Ast,
    Ssa,
    S2,
    S3,
}

#[derive(Args)]
pub struct CheckArgs {
    /// The shader file.
    file: PathBuf,
    /// Print a stage's output to stdout.
    #[arg(long)]
    emit: Option<Emit>,
    /// JIT-compile s1, s2 and s3 and print compile time and code size per variant.
    #[arg(long)]
    stats: bool,
    /// JIT-compile s1, s2 and s3 and print one JSON line per variant:
    /// `{"variant": "s1", "compile_ms": .., "eval_ns": ..}` (default parameter values,
    /// fixed seeded inputs; single-threaded).
    #[arg(long)]
    bench: bool,
}

pub fn run(args: CheckArgs) -> ExitCode {
    let color = super::stderr_is_terminal();
    if let Some(Emit::Ast) = args.emit {
        let file = args.file.display().to_string();
        let text = match compile::read_shader_file(&args.file) {
            Ok(bytes) => bytes,
            Err(e) => {
                eprintln!("{file}: error: {e}");
                return ExitCode::from(1);
            }
        };
        let text = match shadecut::lang::source::decode(&text) {
            Ok(t) => t.to_string(),
            Err(_) => {
                // compile_file reports the location of the bad byte.
                if let Err(e) = compile::compile_file(&args.file) {
                    eprint!("{}", e.render(color));
                }
                return ExitCode::from(1);
            }
        };
        // The tree's printer recurses once per level (a chain of MAX_CHAIN operators is that
        // deep): on the compiler's big stack, as parsing.
        return match shadecut::stack::with_big_stack(|| compile::parse_source(&file, &text).map(|ast| format!("{ast:#?}"))) {
            Ok(tree) => {
                println!("{tree}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprint!("{}", e.render(color));
                ExitCode::from(1)
            }
        };
    }
    let shader = match compile::compile_file(&args.file) {
        Ok(s) => s,
        Err(e) => {
            eprint!("{}", e.render(color));
            return ExitCode::from(1);
        }
    };
    match args.emit {
        Some(Emit::Ssa) => print!("{}", print::print(&shader.program)),
        Some(Emit::S2) => print!("{}", lift::print_lifted(&shader.program, shader.lifting(Variant::S2))),
        Some(Emit::S3) => print!("{}", lift::print_lifted(&shader.program, shader.lifting(Variant::S3))),
        Some(Emit::Ast) | None => {}
    }
    if args.bench {
        return print_bench(shader);
    }
    if args.stats {
        return print_stats(shader);
    }
    ExitCode::SUCCESS
}

fn print_stats(shader: compile::Shader) -> ExitCode {
    let jit = match shadecut::jit::JitShader::new(shader) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    for variant in Variant::ALL {
        if let Err(e) = jit.prepare(variant) {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
        if let Some(s) = jit.stats(variant) {
            let name = variant.name();
            println!("{name}: compile {:.3} ms, code {} bytes, {} IR instructions", s.compile_time.as_secs_f64() * 1e3, s.code_size, s.clif_insts);
        }
    }
    ExitCode::SUCCESS
}

fn print_bench(shader: compile::Shader) -> ExitCode {
    let params = shader.default_params();
    let measured = shadecut::jit::JitShader::new(shader).and_then(|jit| shadecut::jit::bench::measure(&jit, &shadecut::jit::bench::BenchInputs::new(shadecut::jit::bench::BENCH_SEED), &params));
    match measured {
        Ok(costs) => {
            for c in costs {
                println!("{}", serde_json::json!({"variant": c.variant, "compile_ms": c.compile_ms, "eval_ns": c.eval_ns, "fallbacks": c.fallbacks}));
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

