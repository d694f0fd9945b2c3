//! What tightness costs: one row per setting of the bounds' tightening options
//! (`shadecut_runtime::settings::Tightening`), all measured in one run, single thread:
//! - s3 evaluation time (JIT, ns per evaluation: `jit::bench`'s 256 seeded boxes, the
//!   `shadecut check --bench` inputs) on the four shaders the options affect;
//! - s3 median tightness (bound width / sampled range, the `tightness` example's protocol:
//!   300 random boxes, 64 points each, seed 11) on the same shaders;
//! - mdlc on a crop of scenes/textured-dof.toml: pairs per pixel and render time (wall and
//!   this thread's CPU time).
//!
//! Run: `cargo run --release --example tightening` (docs/PERFORMANCE.md has its output).

use std::time::Instant;

use shadecut::abi::Variant;
use shadecut::compile::compile_file;
use shadecut::jit::JitShader;
use shadecut::jit::bench::{BenchInputs, measure};
use shadecut::render::film::Window;
use shadecut::render::job::{JobOptions, render};
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::Stats;
use shadecut::testkit::soundness::{Rng, check_box, median, random_boxes, tightness_ratios};
use shadecut_runtime::settings::{self, Tightening};

const SHADERS: [&str; 4] = ["textured_ward", "marble", "wood", "glossy_normalmap"];
const SCENE: &str = "scenes/textured-dof.toml";
/// The crop: the right half of the tiled sphere and the left of the wood block.
const CROP: Window = Window { x0: 16, y0: 48, x1: 80, y1: 80 };

fn thread_cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace().next().and_then(|x| x.parse::<f64>().ok()).map_or(f64::NAN, |v| v * 1e-9)
}

fn tightness(shader: &shadecut::compile::Shader) -> f64 {
    let params = shader.default_params();
    let mut rng = Rng::new(11);
    let mut all = Vec::new();
    for _ in 0..300 {
        let boxes = random_boxes(&mut rng, Variant::S3);
        match check_box(shader, Variant::S3, &boxes, &params, 64, &mut rng) {
            Ok(report) => all.extend(tightness_ratios(&report)),
            Err(v) => panic!("UNSOUND {}: {v:?}", shader.file),
        }
    }
    median(&mut all).unwrap_or(f64::NAN)
}

fn main() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let rows: [(&str, Tightening); 9] = [
        ("off", Tightening::OFF),
        ("noise_pieces = 1", Tightening { noise_pieces: 1, ..Tightening::OFF }),
        ("noise_pieces = 8", Tightening { noise_pieces: 8, ..Tightening::OFF }),
        ("noise_pieces = 64", Tightening { noise_pieces: 64, ..Tightening::OFF }),
        ("texture_exact = 16", Tightening { texture_exact: 16, ..Tightening::OFF }),
        ("texture_exact = 256", Tightening { texture_exact: 256, ..Tightening::OFF }),
        ("texture_nodes = 256", Tightening { texture_nodes: 256, ..Tightening::OFF }),
        ("default: noise_pieces = 1, texture_exact = 16, texture_nodes = 256", Tightening::DEFAULT),
        ("all: noise_pieces = 64, texture_exact = 256, texture_nodes = 256", Tightening { noise_pieces: 64, texture_exact: 256, texture_nodes: 256 }),
    ];
    let compile = |n: &str| compile_file(&root.join("shaders").join(format!("{n}.sl"))).unwrap_or_else(|e| panic!("{e}"));
    let shaders: Vec<_> = SHADERS.iter().map(|n| compile(n)).collect();
    let jits: Vec<_> = SHADERS.iter().map(|n| JitShader::new(compile(n)).unwrap_or_else(|e| panic!("{e}"))).collect();
    let inputs = BenchInputs::new(1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a pool");
    let mut stats = Stats::default();
    let scene = Scene::load(&root.join(SCENE), &Overrides::default(), &mut stats).unwrap_or_else(|e| panic!("{e}"));
    let px = ((CROP.x1 - CROP.x0) * (CROP.y1 - CROP.y0)) as f64;
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("crop x {}..{} y {}..{} of {SCENE} ({}x{}, {} spp), one thread; load average at start: {}", CROP.x0, CROP.x1, CROP.y0, CROP.y1, scene.render.width, scene.render.height, scene.render.spp, load.trim());
    println!();
    println!("| setting | s3 ns: {} | s3 tightness: {} | mdlc pairs/px | mdlc s (wall) | mdlc s (CPU) |", SHADERS.join(" / "), SHADERS.join(" / "));
    println!("|---|---|---|---|---|---|");
    for (name, t) in rows {
        settings::set(t);
        let ns: Vec<String> = jits
            .iter()
            .zip(&shaders)
            .map(|(j, s)| {
                let costs = measure(j, &inputs, &s.default_params()).unwrap_or_else(|e| panic!("{e}"));
                let s3 = costs.iter().find(|c| c.variant == Variant::S3.name()).expect("s3 measured");
                format!("{:.0}", s3.eval_ns)
            })
            .collect();
        let tight: Vec<String> = shaders.iter().map(|s| format!("{:.2}", tightness(s))).collect();
        let mut stats = Stats::default();
        let (wall, cpu) = pool.install(|| {
            let (t0, c0) = (Instant::now(), thread_cpu());
            render(&scene, CROP, &[], &JobOptions::default(), &|_, _| {}, &mut stats).unwrap_or_else(|e| panic!("{e}"));
            (t0.elapsed().as_secs_f64(), thread_cpu() - c0)
        });
        let pairs = stats.counts.get("cut_size_sum").copied().unwrap_or(0) as f64 / px;
        println!("| {name} | {} | {} | {pairs:.1} | {wall:.2} | {cpu:.2} |", ns.join(" / "), tight.join(" / "));
    }
    settings::set(Tightening::DEFAULT);
}
