//! The check behind the `scene_file` fuzz target: arbitrary bytes as a scene TOML, with a small
//! OBJ and an image file beside it, must load or fail with an error, and what loads must render
//! a few pixels with every integrator, with no panic and within a small memory budget.
//!
//! The input is split at its first two NUL bytes: scene text, OBJ text, image bytes. The scene
//! can name `mesh.obj`, `image.png` and `image.exr` (both the image bytes), the library shaders
//! as `shaders/NAME.sl`, and `image.sl`, a shader that samples `image.png`.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use crate::budget::limit_process_budget;
use crate::render::film::{Aov, Window};
use crate::render::job::{self, JobOptions};
use crate::render::scene::{IntegratorKind, Overrides, Scene};
use crate::render::stats::Stats;

/// The memory a fuzzed scene may plan to use: far below the fuzzer's RSS limit.
pub const FUZZ_BUDGET_BYTES: u64 = 512 << 20;

const IMAGE_SHADER: &str = "color image_shader()\n{\n    color c = texture(\"image.png\", S, T);\n    return c * max(dot(N, L), 0) / PI;\n}\n";

/// A directory of this process's with the library shaders reachable as `shaders/`.
fn work_dir(shaders: &Path) -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("shadecut-scene-fuzz-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        #[cfg(unix)]
        let _ = std::os::unix::fs::symlink(shaders, dir.join("shaders"));
        let _ = std::fs::write(dir.join("image.sl"), IMAGE_SHADER);
        dir
    })
}

/// How far an input got: whether the scene loaded, and which integrators rendered it.
#[derive(Debug, Default, PartialEq)]
pub struct Outcome {
    pub loaded: bool,
    pub rendered: Vec<IntegratorKind>,
    /// The first error, when the scene did not load or an integrator refused it.
    pub error: Option<String>,
}

/// See the module docs. `shaders` is the library's shader directory.
pub fn scene_file(data: &[u8], shaders: &Path) -> Result<Outcome, String> {
    // One input at a time: they share the work directory (tests call this from several threads).
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    limit_process_budget(FUZZ_BUDGET_BYTES);
    let dir = work_dir(shaders);
    let mut parts = data.splitn(3, |&b| b == 0);
    let (scene, obj, image) = (parts.next().unwrap_or(&[]), parts.next().unwrap_or(&[]), parts.next().unwrap_or(&[]));
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).map_err(|e| format!("cannot write the fuzz input {name}: {e}"));
    write("scene.toml", scene)?;
    write("mesh.obj", obj)?;
    write("image.png", image)?;
    write("image.exr", image)?;
    let mut stats = Stats::default();
    let mut outcome = Outcome::default();
    let mut scene = match Scene::load(&dir.join("scene.toml"), &Overrides::default(), &mut stats) {
        Ok(scene) => scene,
        Err(e) => {
            outcome.error = Some(e.to_string());
            return Ok(outcome);
        }
    };
    outcome.loaded = true;
    // A few pixels and samples: the point is every code path on odd input, not the image.
    scene.render.spp = scene.render.spp.min(2);
    scene.render.max_depth = scene.render.max_depth.min(3);
    scene.vpl.direct = scene.vpl.direct.min(64);
    scene.vpl.indirect = scene.vpl.indirect.min(16);
    scene.lightcuts.max_cut = scene.lightcuts.max_cut.min(64);
    let (w, h) = (scene.render.width, scene.render.height);
    let window = Window { x0: 0, y0: 0, x1: w.min(3), y1: h.min(3) };
    for kind in [IntegratorKind::Path, IntegratorKind::Brute, IntegratorKind::Lightcuts, IntegratorKind::Mdlc] {
        scene.render.integrator = kind;
        let film = match job::render(&scene, window, &Aov::ALL, &JobOptions { check_bounds: true, ..JobOptions::default() }, &|_, _| {}, &mut Stats::default()) {
            Ok(film) => film,
            Err(e) => {
                outcome.error.get_or_insert(e.to_string());
                continue;
            }
        };
        if film.rgb.len() != window.pixels() {
            return Err(format!("{}: {} pixels for a window of {}", kind.name(), film.rgb.len(), window.pixels()));
        }
        outcome.rendered.push(kind);
    }
    Ok(outcome)
}
