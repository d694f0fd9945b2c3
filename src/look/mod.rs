//! Look development (`shadecut look`): a scene held open, rendered progressively, and reloaded
//! piece by piece as its files change. Owns the [`Session`] (the scene, its compiled shaders in
//! a [`ShaderRegistry`], the parameter values set from the page, the current problems),
//! the progression ([`progress`]), the file watcher ([`watch`]) and the loop that ties them
//! to the page's requests ([`driver`]). Does not print or serve HTTP: that is `cli::look`.
//!
//! What a change reloads:
//! - a shader file: that shader alone is recompiled through the registry; if it does not
//!   compile, the previous version stays and keeps rendering, and its diagnostics are the
//!   current problems until a later save compiles;
//! - a texture: the shaders that read it are recompiled (a half-written image is such a
//!   compile error, retried on its next change);
//! - the scene file, a mesh or the environment map: the scene is read and built again, reusing
//!   every compiled shader (only a shader the scene did not use before is compiled); if it
//!   does not load, the previous scene stays;
//! - a parameter set from the page: the material's run-time values; nothing is compiled;
//! - the view (orbit, pan, zoom from the page): the camera alone, nothing else is rebuilt;
//! - the integrator chosen on the page: the scene is built again with it, reusing every
//!   compiled shader.
//! Every change that swaps something restarts the progression. The page's parameter values
//! and view stay across reloads of the scene file (the page's "reset view" drops the view).

pub mod driver;
pub mod params;
pub mod problem;
pub mod progress;
pub mod watch;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::compile;
use crate::jit::registry::ShaderRegistry;
use crate::jit::registry::RegistryError;
use glam::Vec3;

use crate::render::camera::Camera;
use crate::render::film::{Aov, Film, Window};
use crate::render::job::{self, JobOptions, RenderError};
use crate::render::scene::{IntegratorKind, Overrides, Scene};
use crate::render::stats::Stats;
pub use problem::Problem;
use progress::Progression;

/// What one reload did, for its terminal line.
#[derive(Clone, Debug, Default)]
pub struct Reload {
    /// What changed, e.g. `shader diffuse.sl` or `scene`.
    pub what: Vec<String>,
    /// Shaders compiled (successfully or not).
    pub compiled: u32,
    pub compile_time: Duration,
    /// Whether something was swapped in (so the progression restarted).
    pub restarted: bool,
}

/// One pass folded into the image.
#[derive(Clone, Copy, Debug)]
pub struct Pass {
    pub pass: u32,
    pub spp: u32,
    pub total_spp: u32,
    /// The samples the progression stops at.
    pub target_spp: u32,
    pub took: Duration,
}

/// A view set from the page: the camera at `position` looking at `look_at`, with `up` as the
/// up direction, and the plane through `look_at` in focus.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
}

impl View {
    /// `camera` moved to this view: its field of view, aspect and aperture kept.
    fn apply(&self, camera: &Camera) -> Result<Camera, String> {
        if !(self.position.is_finite() && self.look_at.is_finite() && self.up.is_finite()) {
            return Err("the view must be finite".into());
        }
        let to = self.look_at - self.position;
        let forward = to.normalize_or_zero();
        let right = forward.cross(self.up).normalize_or_zero();
        if forward == Vec3::ZERO || right == Vec3::ZERO || !forward.is_finite() || !right.is_finite() {
            return Err("the view needs a look_at apart from its position and an up not along the view".into());
        }
        Ok(Camera { position: self.position, right, up: right.cross(forward), forward, focus_distance: to.length(), ..*camera })
    }
}

/// The open scene and everything reloading it needs.
pub struct Session {
    path: PathBuf,
    overrides: Overrides,
    registry: ShaderRegistry,
    pub scene: Scene,
    /// Values set from the page, by (material, parameter); re-applied after a scene reload.
    edits: BTreeMap<(String, String), Vec<f32>>,
    /// Shaders (by canonical path) whose last compile failed, with why.
    broken: BTreeMap<PathBuf, Vec<Problem>>,
    /// Why the last scene load failed, if it did.
    scene_problem: Option<Problem>,
    /// The bytes each shader (by canonical path) was last compiled from here: a batch of file
    /// events that leaves a shader's text as it was (a save split across batches, a rescan)
    /// compiles nothing.
    compiled_bytes: BTreeMap<PathBuf, Vec<u8>>,
    /// Shaders compiled since the start, the first load included.
    pub compiles: u64,
    /// The view set from the page, if any; re-applied after a scene reload.
    view: Option<View>,
    /// The camera the scene file gives, which "reset view" goes back to.
    file_camera: Camera,
    /// The preview's exposure in stops (the PNG only: the EXR stays as rendered).
    pub exposure: f32,
    /// The AOV shown instead of the image, if any (its passes are folded as the image's are).
    pub shown_aov: Option<Aov>,
    pub progression: Progression,
    /// Set by whoever sends the loop a request, so that the pass under way stops at its next
    /// tile instead of finishing (its samples are dropped; the loop then takes the request).
    pub interrupt: Arc<AtomicBool>,
    /// Passes interrupted, and drafts shown, since the start.
    pub interrupted: u64,
    pub drafts: u64,
}

/// `path` made absolute with links in its folder resolved, also for a file that is missing
/// for a moment (an editor's save by rename).
pub fn canonical(path: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(path) {
        return c;
    }
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    match (absolute.parent().and_then(|d| std::fs::canonicalize(d).ok()), absolute.file_name()) {
        (Some(dir), Some(name)) => dir.join(name),
        _ => absolute,
    }
}

impl Session {
    /// Loads the scene (its errors are the caller's to report: there is nothing to show yet).
    pub fn open(path: &Path, overrides: Overrides) -> Result<Session, String> {
        let registry = ShaderRegistry::new();
        let scene = Scene::load(path, &overrides, &mut Stats::default()).map_err(|e| e.to_string())?;
        let mut session = Session { path: path.to_path_buf(), overrides, registry, progression: progression_of(&scene), file_camera: scene.camera, scene, edits: BTreeMap::new(), broken: BTreeMap::new(), compiled_bytes: BTreeMap::new(), scene_problem: None, compiles: 0, view: None, exposure: 0.0, shown_aov: None, interrupt: Arc::default(), interrupted: 0, drafts: 0 };
        session.compiles += session.register_new_shaders() as u64;
        Ok(session)
    }

    /// Records every material's shader in the registry that it does not hold yet; returns how
    /// many were new (compiled by the scene load).
    fn register_new_shaders(&mut self) -> u32 {
        let mut new = 0;
        for m in &self.scene.materials {
            let file = Path::new(&m.shader.shader().file);
            if self.registry.get(file).is_none() {
                self.registry.insert(file, m.shader.clone());
                new += 1;
            }
        }
        new
    }

    /// The scene's input files (scene, shaders, textures, meshes, environment map).
    pub fn inputs(&self) -> &[PathBuf] {
        &self.scene.inputs
    }

    /// The current problems: the broken shaders the scene uses, then the scene's.
    pub fn problems(&self) -> Vec<Problem> {
        let used: BTreeSet<PathBuf> = self.scene.materials.iter().map(|m| canonical(Path::new(&m.shader.shader().file))).collect();
        let shaders = self.broken.iter().filter(|(path, _)| used.contains(*path)).flat_map(|(_, p)| p);
        shaders.chain(&self.scene_problem).cloned().collect()
    }

    /// Reloads what `changed` (paths as the watcher reports them) touches; `None` for every
    /// input (the watcher missed events).
    pub fn reload(&mut self, changed: Option<&[PathBuf]>) -> Reload {
        let changed: Option<BTreeSet<PathBuf>> = changed.map(|c| c.iter().map(|p| canonical(p)).collect());
        let touched = |p: &Path| changed.as_ref().is_none_or(|c| c.contains(&canonical(p)));
        let mut reload = Reload::default();
        // The shaders to compile, each with the bytes read for it (`None`: unreadable).
        let mut shaders: BTreeMap<PathBuf, Option<Vec<u8>>> = BTreeMap::new();
        for path in self.registry.paths() {
            let Some(current) = self.registry.get(&path) else { continue };
            let texture_touched = current.shader().texture_files.iter().any(|t| touched(t));
            if !touched(&path) && !texture_touched {
                continue;
            }
            let bytes = compile::read_shader_file(&path).ok();
            if !texture_touched && bytes.is_some() && bytes.as_ref() == self.compiled_bytes.get(&path) {
                continue;
            }
            shaders.insert(path, bytes);
        }
        let scene_touched = touched(&self.path);
        let other_input = self.scene.inputs.iter().any(|p| touched(p) && self.registry.get(p).is_none() && canonical(p) != canonical(&self.path) && !self.is_texture(p));
        let mut swapped = false;
        // Compiled under the name the scene gives it (diagnostics name the file as the scene does).
        let given: BTreeMap<PathBuf, PathBuf> = self.scene.materials.iter().map(|m| (canonical(Path::new(&m.shader.shader().file)), PathBuf::from(&m.shader.shader().file))).collect();
        for (path, bytes) in shaders {
            reload.what.push(format!("shader {}", short(&path)));
            let t = Instant::now();
            let name = given.get(&path).unwrap_or(&path);
            let result = match bytes {
                Some(bytes) => {
                    let result = self.registry.reload_bytes(name, &bytes);
                    self.compiled_bytes.insert(path.clone(), bytes);
                    result
                }
                None => self.registry.reload(name),
            };
            reload.compile_time += t.elapsed();
            reload.compiled += 1;
            self.compiles += 1;
            match result {
                Ok(_) => {
                    self.broken.remove(&path);
                    swapped = true;
                }
                Err(RegistryError::Compile(e)) => {
                    self.broken.insert(path.clone(), Problem::from_compile(&e));
                }
                Err(e) => {
                    self.broken.insert(path.clone(), vec![Problem::whole(&path.display().to_string(), e.to_string())]);
                }
            }
        }
        // A scene that failed to load may be fixed by any file, e.g. a new shader it names.
        let retry = self.scene_problem.is_some() && changed.as_ref().is_none_or(|c| !c.is_empty());
        if scene_touched || other_input || swapped || retry {
            if scene_touched || retry {
                reload.what.insert(0, "scene".into());
            } else if other_input {
                reload.what.push("scene input".into());
            }
            let t = Instant::now();
            // Geometry is kept only when the watcher named what changed, no mesh (nor any
            // other input but the scene file and shaders) was among it, and the scene held now
            // is the file's last load (a mesh may have changed while the file was broken).
            swapped |= self.reload_scene(&mut reload, changed.is_some() && !other_input && self.scene_problem.is_none());
            reload.compile_time += t.elapsed();
        }
        reload.restarted = swapped;
        if swapped {
            self.restart_progression();
        }
        reload
    }

    fn is_texture(&self, p: &Path) -> bool {
        let p = canonical(p);
        self.scene.materials.iter().any(|m| m.shader.shader().texture_files.iter().any(|t| canonical(t) == p))
    }

    /// Builds the scene again with the registry's shaders, keeping its geometry and BVH if
    /// `meshes_unchanged` and its shapes read as before; keeps the old scene on failure.
    fn reload_scene(&mut self, reload: &mut Reload, meshes_unchanged: bool) -> bool {
        let registry = &self.registry;
        let previous = meshes_unchanged.then_some(&self.scene);
        match Scene::load_reusing(&self.path, &self.overrides, &mut Stats::default(), &|p| registry.get(p), previous) {
            Ok(scene) => {
                self.scene = scene;
                self.scene_problem = None;
                let new = self.register_new_shaders();
                reload.compiled += new;
                self.compiles += new as u64;
                // The page's view and values stay while they apply.
                self.file_camera = self.scene.camera;
                if let Some(view) = self.view {
                    match view.apply(&self.scene.camera) {
                        Ok(camera) => self.scene.camera = camera,
                        Err(_) => self.view = None,
                    }
                }
                let edits = std::mem::take(&mut self.edits);
                for ((material, param), value) in edits {
                    if params::set(&mut self.scene.materials, &material, &param, &value).is_ok() {
                        self.edits.insert((material, param), value);
                    }
                }
                true
            }
            Err(e) => {
                self.scene_problem = Some(Problem::whole(&self.path.display().to_string(), e.to_string()));
                false
            }
        }
    }

    /// Sets a parameter from the page (see [`params::set`]) and restarts the progression.
    pub fn set_param(&mut self, material: &str, param: &str, value: &[f32]) -> Result<(), String> {
        params::set(&mut self.scene.materials, material, param, value)?;
        self.edits.insert((material.to_string(), param.to_string()), value.to_vec());
        self.restart_progression();
        Ok(())
    }

    /// Moves the camera to `view` (`None`: back to the scene file's camera) and restarts the
    /// progression; nothing else is rebuilt.
    pub fn set_view(&mut self, view: Option<View>) -> Result<(), String> {
        match view {
            Some(v) => {
                self.scene.camera = v.apply(&self.scene.camera)?;
                self.view = Some(v);
            }
            None => {
                self.view = None;
                self.scene.camera = self.file_camera;
            }
        }
        self.restart_progression();
        Ok(())
    }

    /// The image as the preview shows it: scaled by the exposure. An AOV of distances or
    /// counts (depth, position, cut size, NaN samples) is first scaled so that its largest
    /// finite value is 1.
    pub fn preview(&self) -> Vec<Vec3> {
        let mut scale = self.exposure.exp2();
        let image = self.progression.image();
        if matches!(self.shown_aov, Some(Aov::Depth | Aov::Position | Aov::CutSize | Aov::Nan)) {
            let largest = image.iter().flat_map(|c| c.abs().to_array()).filter(|v| v.is_finite()).fold(0.0f32, f32::max);
            if largest > 0.0 {
                scale /= largest;
            }
        }
        if scale == 1.0 { image } else { image.into_iter().map(|c| c * scale).collect() }
    }

    /// Shows `aov` instead of the image (`None`: the image again), from a new progression.
    pub fn show_aov(&mut self, aov: Option<Aov>) {
        self.shown_aov = aov;
        self.restart_progression();
    }

    /// Sets the preview's exposure in stops, within +-16: nothing is rendered again.
    pub fn set_exposure(&mut self, stops: f32) -> Result<(), String> {
        if !(stops.abs() <= 16.0) {
            return Err(format!("exposure {stops}: must be between -16 and 16 stops"));
        }
        self.exposure = stops;
        Ok(())
    }

    /// Whether the camera is the page's rather than the scene file's.
    pub fn view_is_set(&self) -> bool {
        self.view.is_some()
    }

    /// Renders with `kind` from now on: the scene is built again with it (what an integrator
    /// prepares, such as bounding variants, is made then), reusing the compiled shaders.
    pub fn set_integrator(&mut self, kind: IntegratorKind) -> Result<Reload, String> {
        let before = self.overrides.integrator;
        self.overrides.integrator = Some(kind);
        let mut reload = Reload { what: vec![format!("integrator {}", kind.name())], ..Reload::default() };
        let t = Instant::now();
        if !self.reload_scene(&mut reload, self.scene_problem.is_none()) {
            self.overrides.integrator = before;
            let why = self.scene_problem.take().map_or_else(|| "the scene did not load".to_string(), |p| p.message);
            return Err(format!("integrator {}: {why}", kind.name()));
        }
        reload.compile_time = t.elapsed();
        reload.restarted = true;
        self.restart_progression();
        Ok(reload)
    }

    /// A new progression after a change (with a draft first if passes are slow).
    fn restart_progression(&mut self) {
        let r = &self.scene.render;
        self.progression = self.progression.restarted(r.width, r.height, r.spp);
    }

    /// Renders the next pass and folds it in (or the draft after a change, shown but not
    /// folded in); `None` once the scene's samples are reached, or when the pass was
    /// interrupted (nothing is folded in then).
    pub fn render_pass(&mut self) -> Option<Result<Pass, Problem>> {
        if let Some(scale) = self.progression.draft_due() {
            return self.render_draft(scale);
        }
        let spp = self.progression.next_pass()?;
        let pass = self.progression.passes;
        let seed = self.scene.render.seed.wrapping_add(pass as u64);
        let t = Instant::now();
        let (w, h) = (self.progression.width, self.progression.height);
        // Each pass draws new samples: its own seed, the first pass the scene's.
        let film = self.render_film((w, h), spp, seed)?;
        let took = t.elapsed();
        Some(film.map(|film| {
            self.progression.fold(&self.shown(&film), spp, took);
            let p = &self.progression;
            Pass { pass: p.shown_passes(), spp, total_spp: p.spp, target_spp: p.target, took }
        }))
    }

    /// The draft: one sample per block of `scale x scale` pixels (the scene rendered at that
    /// fraction of its size, the same view), shown in place of the image.
    fn render_draft(&mut self, scale: u32) -> Option<Result<Pass, Problem>> {
        let t = Instant::now();
        let (w, h) = (self.progression.width.div_ceil(scale), self.progression.height.div_ceil(scale));
        let film = self.render_film((w, h), 1, self.scene.render.seed)?;
        let took = t.elapsed();
        Some(film.map(|film| {
            self.progression.show_draft(&self.shown(&film), scale);
            self.drafts += 1;
            let p = &self.progression;
            Pass { pass: p.shown_passes(), spp: 0, total_spp: 0, target_spp: p.target, took }
        }))
    }

    /// Renders the scene at `size` with `spp` samples and `seed`; `None` if interrupted. A
    /// failure stops the progression until something changes (it is not retried).
    fn render_film(&mut self, size: (u32, u32), spp: u32, seed: u64) -> Option<Result<Film, Problem>> {
        let r = &mut self.scene.render;
        let kept = (r.width, r.height, r.spp, r.seed);
        (r.width, r.height, r.spp, r.seed) = (size.0, size.1, spp, seed);
        let aovs: Vec<Aov> = self.shown_aov.into_iter().collect();
        let options = JobOptions { interrupt: Some(&self.interrupt), ..JobOptions::default() };
        let result = job::render(&self.scene, Window::full(size.0, size.1), &aovs, &options, &|_, _| {}, &mut Stats::default());
        let r = &mut self.scene.render;
        (r.width, r.height, r.spp, r.seed) = kept;
        match result {
            Ok(film) => Some(Ok(film)),
            Err(RenderError::Interrupted) => {
                self.interrupted += 1;
                None
            }
            Err(e) => {
                self.progression.target = self.progression.spp;
                Some(Err(Problem::whole(&self.path.display().to_string(), e.to_string())))
            }
        }
    }

    /// What a pass's film shows: the image, or the AOV asked for.
    fn shown(&self, film: &Film) -> Vec<Vec3> {
        match self.shown_aov {
            Some(aov) => shown_values(film, aov),
            None => film.rgb.clone(),
        }
    }
}

/// An AOV's values as colours: three channels as they are (a normal mapped from [-1, 1] to
/// [0, 1]), one channel as grey; what is not finite (the depth of a miss) as black.
fn shown_values(film: &Film, aov: Aov) -> Vec<Vec3> {
    let Some((_, channels)) = film.aovs.iter().find(|(a, _)| *a == aov) else { return film.rgb.clone() };
    let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
    (0..film.rgb.len())
        .map(|i| match channels.as_slice() {
            [x, y, z] if aov == Aov::Normal => Vec3::new(x[i], y[i], z[i]) * 0.5 + Vec3::splat(0.5),
            [x, y, z] => Vec3::new(finite(x[i]), finite(y[i]), finite(z[i])),
            [v] => Vec3::splat(finite(v[i])),
            _ => Vec3::ZERO,
        })
        .collect()
}

fn progression_of(scene: &Scene) -> Progression {
    Progression::new(scene.render.width, scene.render.height, scene.render.spp)
}

/// A file's name for a terminal line.
fn short(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}
