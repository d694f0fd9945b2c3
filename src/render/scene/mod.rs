//! A scene: read from its TOML file ([`file`]), with shaders compiled, meshes loaded, the
//! BVH built and lights gathered; everything an integrator needs, and nothing it does not
//! (no shader variant beyond s1 is compiled here).

pub mod error;
pub mod file;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::{Mat4, Quat, Vec3};
use toml::Spanned;

use crate::budget::{Bytes, MemoryBudget};
use super::camera::{Camera, CameraError};
use super::geometry::accel::{Accel, BUILD_BYTES_PER_PRIMITIVE};
use super::geometry::{Geometry, MAX_COORDINATE, Mesh, Shape, Sphere, fur, generated, mesh};
use super::light::vpl::{self, VplSet, VplSettings};
use super::light::{EnvMap, Light, Lights};
use super::material::{AnalyticModel, Material};
use super::sampling::{MAX_SPP, too_many_samples};
use super::stats::{Stats, add};
use crate::compile::{compile_file, texture_error_message};
use crate::jit::{JitOptions, JitShader};
pub use error::SceneError;
pub use file::{BoundsKind, BsdfSampling, FilterKind, GatherBounds, IntegratorKind, LightKind, LightcutsSection, PhotonSampling, PhotonSection, RenderSection, Representatives, ShapeKind, VplSection};

#[derive(Debug)]
pub struct Scene {
    pub path: PathBuf,
    pub render: RenderSection,
    pub vpl: VplSection,
    pub lightcuts: LightcutsSection,
    pub photon: PhotonSection,
    pub camera: Camera,
    pub materials: Vec<Material>,
    /// Shared, so that a reload whose shapes did not change keeps it ([`Scene::load_reusing`]).
    pub accel: Arc<Accel>,
    pub lights: Lights,
    /// Every file the scene was read from: the scene file, shaders, their textures, meshes and
    /// the environment map. Outputs may not overwrite them; look development watches them.
    pub inputs: Vec<PathBuf>,
    /// What the geometry was built from: the `[[shape]]` tables as read and the materials'
    /// names (which number the shapes' materials).
    geometry_key: String,
}

/// Options given on the command line that change the scene as read.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--set key.path=value`.
    pub set: Vec<(String, String)>,
    pub spp: Option<u32>,
    pub seed: Option<u64>,
    pub integrator: Option<IntegratorKind>,
    pub bsdf_sampling: Option<BsdfSampling>,
    /// How the materials' shaders are compiled (`--interval-code`).
    pub jit: JitOptions,
    /// Told how far the BVH build is.
    pub build_progress: ProgressHook,
}

/// A callback for a long phase, `(done, total)`, `(0, total)` first; none by default.
#[derive(Clone, Default)]
pub struct ProgressHook(pub Option<Arc<dyn Fn(usize, usize) + Send + Sync>>);

impl std::fmt::Debug for ProgressHook {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "ProgressHook(set)" } else { "ProgressHook(none)" })
    }
}

struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
    dir: &'a Path,
    /// The `--set` overrides applied to `text`.
    set: &'a [(String, String)],
    /// The input files read so far (see [`Scene::inputs`]).
    inputs: std::cell::RefCell<Vec<PathBuf>>,
    jit: JitOptions,
    budget: MemoryBudget,
    /// Bytes the scene holds so far by [`Ctx::hold`]: textures, environment map, meshes and
    /// the BVH build's share of their primitives.
    held: std::cell::Cell<u128>,
}

impl Ctx<'_> {
    fn err<T>(&self, span: std::ops::Range<usize>, message: impl std::fmt::Display) -> Result<T, SceneError> {
        if !self.set.is_empty() {
            // The spans are in the rewritten scene, not in the file.
            return Err(SceneError::AfterSet { file: self.file.to_string(), set: self.set.to_vec(), message: message.to_string() });
        }
        Err(file::located(self.file, self.text, Some(span), &message.to_string()))
    }

    fn resolve(&self, p: &str) -> PathBuf {
        let path = Path::new(p);
        if path.is_absolute() { path.to_path_buf() } else { self.dir.join(path) }
    }

    /// Refuses `bytes` more on top of what the scene holds, if that is over the budget.
    fn fits(&self, span: std::ops::Range<usize>, what: String, bytes: u128) -> Result<(), SceneError> {
        // Stated alone when it is over the budget alone, else with what it is added to.
        self.budget.check(&what, 1, bytes).or_else(|e| self.err(span.clone(), e))?;
        let held = self.held.get();
        self.budget.check(format!("{what} and the {} the scene holds before it", Bytes(held)), 1, held.saturating_add(bytes)).or_else(|e| self.err(span, e))
    }

    /// [`Ctx::fits`], then counts the bytes as held.
    fn hold(&self, span: std::ops::Range<usize>, what: String, bytes: u128) -> Result<(), SceneError> {
        self.fits(span, what, bytes)?;
        self.held.set(self.held.get() + bytes);
        Ok(())
    }

    /// What the budget has left after what the scene holds.
    fn remaining(&self) -> u64 {
        (self.budget.bytes as u128).saturating_sub(self.held.get()) as u64
    }

    /// [`Ctx::resolve`] for a file the scene reads, which is recorded as an input.
    fn input(&self, p: &str) -> PathBuf {
        let path = self.resolve(p);
        self.inputs.borrow_mut().push(path.clone());
        path
    }
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Scene {
    /// Reads and builds the scene. Errors name the file and place (a shader's own
    /// diagnostics for a shader that does not compile).
    pub fn load(path: &Path, overrides: &Overrides, stats: &mut Stats) -> Result<Scene, SceneError> {
        Scene::load_reusing(path, overrides, stats, &|_| None, None)
    }

    /// [`Scene::load`], taking each shader from `compiled` (by the path the scene names) where
    /// it has one instead of compiling it: look development reloads a scene with the shaders it
    /// already holds, recompiling only those that changed. With `previous` (the same file
    /// loaded before, none of whose meshes changed since: the caller vouches for that), the
    /// geometry and its BVH are kept when the `[[shape]]` tables and the materials' names
    /// read as they did: an edit of the lights, camera or settings rebuilds neither.
    pub fn load_reusing(path: &Path, overrides: &Overrides, stats: &mut Stats, compiled: &dyn Fn(&Path) -> Option<Arc<JitShader>>, previous: Option<&Scene>) -> Result<Scene, SceneError> {
        let t0 = Instant::now();
        let name = path.display().to_string();
        let text = read_text(path, &name)?;
        let parsed = file::parse_with_overrides(&name, &text, &overrides.set)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let ctx = Ctx { file: &name, text: &text, dir, set: &overrides.set, inputs: std::cell::RefCell::new(vec![path.to_path_buf()]), jit: overrides.jit, budget: MemoryBudget::of_machine(), held: Default::default() };
        stats.phase("parse scene", t0.elapsed());
        let render = render_settings(&name, &parsed, overrides)?;
        let vpl = parsed.vpl.clone();
        let lightcuts = parsed.lightcuts.clone();
        // `inf` was "must be a non-negative number": it is one, but not finite.
        for (key, value) in [("lightcuts.error", lightcuts.error), ("lightcuts.spread", lightcuts.spread), ("vpl.min_distance", vpl.min_distance)] {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(SceneError::whole(&name, format!("{key} = {value}: must be a finite number >= 0")));
            }
        }
        if lightcuts.max_cut == 0 {
            return Err(SceneError::whole(&name, "lightcuts.max_cut = 0: a cut needs max_cut at least 1"));
        }
        let photon = photon_settings(&ctx, parsed.photon.as_ref(), render.spp)?;
        let camera = build_camera(&ctx, &parsed.camera, &render)?;

        let t1 = Instant::now();
        let (materials, material_index) = build_materials(&ctx, &parsed.materials, stats, compiled)?;
        stats.phase("compile shaders", t1.elapsed());

        let geometry_key = geometry_key(&parsed);
        let kept = previous.filter(|p| p.path == path && p.geometry_key == geometry_key).map(|p| p.accel.clone());
        let t2 = Instant::now();
        let mut shapes = Vec::new();
        if let Some(accel) = &kept {
            // Still the scene's inputs (the meshes), and still held against the budget.
            for section in &parsed.shapes {
                if let Some(f) = &section.get_ref().file {
                    ctx.input(f);
                }
            }
            ctx.hold(0..0, "the scene's geometry and BVH".into(), accel.memory_bytes() as u128)?;
        } else {
            for (k, section) in parsed.shapes.iter().enumerate() {
                let shape = build_shape(&ctx, k, section, &material_index)?;
                ctx.hold(section.span(), format!("{}: its mesh and BVH", shape.name), geometry_bytes(&shape.geometry))?;
                shapes.push(shape);
            }
            if shapes.is_empty() {
                return Err(SceneError::whole(&name, "the scene has no [[shape]]"));
            }
        }
        stats.phase("load geometry", t2.elapsed());

        let mut others = Vec::new();
        let mut environment_seen = false;
        for section in &parsed.lights {
            let light = build_light(&ctx, section)?;
            if matches!(light, Light::Environment(_)) {
                if environment_seen {
                    return ctx.err(section.span(), "a scene has at most one `environment` light");
                }
                environment_seen = true;
            }
            others.push(light);
        }
        let accel = match kept {
            Some(accel) => accel,
            None => {
                let t3 = Instant::now();
                let accel = Accel::build_reporting(shapes, &|done, total| {
                    if let Some(hook) = &overrides.build_progress.0 {
                        hook(done, total);
                    }
                });
                stats.phase("build bvh", t3.elapsed());
                Arc::new(accel)
            }
        };
        add(&mut stats.counts.primitives, accel.primitive_count() as u64);
        add(&mut stats.counts.triangles, accel.triangle_count() as u64);
        add(&mut stats.counts.geometry_bytes, accel.memory_bytes() as u64);
        let lights = Lights::new(&accel, others);
        let inputs = ctx.inputs.into_inner();
        Ok(Scene { path: path.to_path_buf(), render, vpl, lightcuts, photon, camera, materials, accel, lights, inputs, geometry_key })
    }

    pub fn material_of_shape(&self, shape: u32) -> &Material {
        &self.materials[self.accel.shapes[shape as usize].material as usize]
    }

    /// The scene's `[vpl]` and `[render]` settings as VPL generation reads them.
    pub fn vpl_settings(&self) -> VplSettings {
        VplSettings { direct: self.vpl.direct, indirect_paths: if self.render.indirect { self.vpl.indirect } else { 0 }, max_depth: self.render.max_depth, min_distance: self.vpl.min_distance }
    }

    /// The scene's virtual point lights (see [`vpl::generate`]).
    pub fn vpls(&self) -> VplSet {
        vpl::generate(&self.accel, &self.lights, &self.materials, &self.vpl_settings(), self.render.seed)
    }
}

/// What a scene's geometry is built from, as text: each `[[shape]]` table as read (every
/// field, floats exactly), and the materials' names in the order that numbers them.
fn geometry_key(parsed: &file::SceneFile) -> String {
    let shapes: Vec<String> = parsed.shapes.iter().map(|s| format!("{:?}", s.get_ref())).collect();
    let materials: Vec<&str> = parsed.materials.keys().map(String::as_str).collect();
    format!("{shapes:?} {materials:?}")
}

/// The scene file's text: a regular file of at most 64 MiB, in UTF-8.
fn read_text(path: &Path, name: &str) -> Result<String, SceneError> {
    let unreadable = |source| SceneError::Read { file: name.to_string(), source };
    let not_a_scene = |message: &str| SceneError::NotAScene { file: name.to_string(), message: message.to_string() };
    let meta = std::fs::metadata(path).map_err(unreadable)?;
    if !meta.is_file() {
        return Err(not_a_scene("not a regular file"));
    }
    if meta.len() > 64 << 20 {
        return Err(not_a_scene("the scene file is larger than 64 MiB"));
    }
    let bytes = std::fs::read(path).map_err(unreadable)?;
    String::from_utf8(bytes).map_err(|e| {
        let (line, col) = file::line_col(&String::from_utf8_lossy(&e.as_bytes()[..e.utf8_error().valid_up_to()]), usize::MAX);
        SceneError::At { file: name.to_string(), line, col, message: "the scene file is not valid UTF-8".into(), snippet: String::new() }
    })
}

/// `[render]` with the command line's overrides, checked.
fn render_settings(name: &str, parsed: &file::SceneFile, overrides: &Overrides) -> Result<RenderSection, SceneError> {
    let mut render = parsed.render.clone();
    if let Some(spp) = overrides.spp {
        render.spp = spp;
    }
    if let Some(seed) = overrides.seed {
        render.seed = seed;
    }
    if let Some(i) = overrides.integrator {
        render.integrator = i;
    }
    if let Some(b) = overrides.bsdf_sampling {
        render.bsdf_sampling = b;
    }
    if render.width == 0 || render.height == 0 || render.width > 1 << 15 || render.height > 1 << 15 {
        return Err(SceneError::whole(name, "render.width and render.height must be between 1 and 32768"));
    }
    if render.spp == 0 {
        return Err(SceneError::whole(name, "render.spp must be at least 1"));
    }
    // Only SPPM refused this (over its passes); every integrator numbers its eye samples so.
    let given = if overrides.spp.is_some() { format!("--spp {}", render.spp) } else { format!("render.spp = {}", render.spp) };
    if let Some(why) = too_many_samples(&given, render.spp) {
        return Err(SceneError::whole(name, why));
    }
    if render.filter != FilterKind::Box {
        return Err(SceneError::whole(name, format!("render.filter `{}`: only `box` is supported", render.filter)));
    }
    Ok(render)
}

/// `[photon]` (the defaults when absent), checked: located at the section.
fn photon_settings(ctx: &Ctx, section: Option<&Spanned<PhotonSection>>, spp: u32) -> Result<PhotonSection, SceneError> {
    let Some(section) = section else { return Ok(PhotonSection::default()) };
    let p = section.get_ref();
    let limits: [(&str, u32, u32, u32); 6] = [
        ("photons", p.photons, 1, 1 << 28),
        ("caustic_photons", p.caustic_photons, 0, 1 << 28),
        ("k", p.k, 1, 4096),
        ("gather_rays", p.gather_rays, 1, 1 << 16),
        ("refinements", p.refinements, 0, 4096),
        ("passes", p.passes, 1, 1 << 16),
    ];
    for (key, value, lo, hi) in limits {
        if !(lo..=hi).contains(&value) {
            return ctx.err(section.span(), format!("photon.{key} = {value}: must be between {lo} and {hi}"));
        }
    }
    // Every pass draws new eye rays: their sample numbers must stay below 2^24.
    if p.passes as u64 * spp as u64 > MAX_SPP as u64 {
        return ctx.err(section.span(), format!("photon.passes = {} with render.spp = {spp}: more than 2^24 eye rays per pixel", p.passes));
    }
    Ok(p.clone())
}

fn build_camera(ctx: &Ctx, section: &Spanned<file::CameraSection>, render: &RenderSection) -> Result<Camera, SceneError> {
    let cam = section.get_ref();
    let cam_span = section.span();
    for (key, v) in [("position", cam.position), ("look_at", cam.look_at), ("up", cam.up)] {
        if !finite3(v) {
            return ctx.err(cam_span.clone(), format!("camera.{key} must be finite"));
        }
    }
    let (position, look_at) = (Vec3::from_array(cam.position), Vec3::from_array(cam.look_at));
    if look_at == position {
        // Checked before the focus distance, which defaults to their distance (0 here).
        return ctx.err(cam_span, CameraError::LookAtPosition);
    }
    let focus = cam.focus_distance.unwrap_or((look_at - position).length());
    if !(cam.aperture >= 0.0 && cam.aperture.is_finite()) || !(focus > 0.0 && focus.is_finite()) {
        return ctx.err(cam_span, "camera.aperture must be >= 0 and camera.focus_distance > 0");
    }
    Camera::new(position, look_at, Vec3::from_array(cam.up), cam.fov, render.width, render.height, cam.aperture, focus).or_else(|e| ctx.err(cam_span.clone(), e))
}

/// The materials in name order, and their indices by name. Each shader file is compiled
/// once, shared by the materials that use it.
fn build_materials(ctx: &Ctx, sections: &std::collections::BTreeMap<String, Spanned<file::MaterialSection>>, stats: &mut Stats, compiled: &dyn Fn(&Path) -> Option<Arc<JitShader>>) -> Result<(Vec<Material>, HashMap<String, u32>), SceneError> {
    let name = ctx.file;
    let mut shaders: HashMap<PathBuf, Arc<JitShader>> = HashMap::new();
    let mut materials = Vec::new();
    let mut material_index = HashMap::new();
    for (mat_name, section) in sections {
        let span = section.span();
        let m = section.get_ref();
        let shader_path = ctx.input(&m.shader);
        let key = shader_path.canonicalize().unwrap_or(shader_path.clone());
        let shader = match shaders.get(&key).cloned().or_else(|| compiled(&shader_path)) {
            Some(s) => {
                if shaders.insert(key, s.clone()).is_none() {
                    ctx.inputs.borrow_mut().extend(s.shader().texture_files.iter().cloned());
                    hold_textures(ctx, span.clone(), mat_name, &s)?;
                }
                s
            }
            None => {
                if shader_path.is_dir() {
                    return ctx.err(span, format!("material `{mat_name}`: shader file {} is a directory", shader_path.display()));
                }
                if !shader_path.exists() {
                    return ctx.err(span, format!("material `{mat_name}`: shader file {} does not exist", shader_path.display()));
                }
                let compiled = compile_file(&shader_path).map_err(|e| SceneError::Shader { file: name.to_string(), material: mat_name.clone(), diagnostics: e.render(false) })?;
                let jit = JitShader::with_options(Arc::new(compiled), ctx.jit).map_err(|error| SceneError::Jit { file: name.to_string(), material: mat_name.clone(), error })?;
                stats.variant_compiled(&shader_path.display().to_string(), "s1");
                let jit = Arc::new(jit);
                ctx.inputs.borrow_mut().extend(jit.shader().texture_files.iter().cloned());
                hold_textures(ctx, span.clone(), mat_name, &jit)?;
                shaders.insert(key, jit.clone());
                jit
            }
        };
        let params = material_params(ctx, mat_name, &shader, &m.params)?;
        let analytic = match &m.analytic {
            Some(model) => Some(AnalyticModel::new(model, shader.shader(), &params).or_else(|e| ctx.err(span.clone(), format!("material `{mat_name}`: {e}")))?),
            None => None,
        };
        material_index.insert(mat_name.clone(), materials.len() as u32);
        materials.push(Material { name: mat_name.clone(), shader, params, two_sided: m.two_sided, analytic });
    }
    Ok((materials, material_index))
}

fn material_params(ctx: &Ctx, mat_name: &str, shader: &JitShader, given: &std::collections::BTreeMap<String, Spanned<toml::Value>>) -> Result<Vec<[f32; 3]>, SceneError> {
    let program = &shader.shader().program;
    let mut params = shader.shader().default_params();
    for (pname, value) in given {
        let span = value.span();
        let Some(i) = shader.shader().param_index(pname) else {
            let names: Vec<&str> = program.params.iter().map(|p| p.name.as_str()).collect();
            return ctx.err(span, format!("material `{mat_name}`: the shader has no parameter `{pname}` (it has: {})", if names.is_empty() { "none".to_string() } else { names.join(", ") }));
        };
        let is_float = program.params[i].ty == crate::ir::Ty::Float;
        let num = |v: &toml::Value| -> Option<f32> {
            match v {
                toml::Value::Float(f) => Some(*f as f32),
                toml::Value::Integer(n) => Some(*n as f32),
                _ => None,
            }
        };
        let v = match value.get_ref() {
            toml::Value::Array(a) if a.len() == 3 && !is_float => {
                let xs: Option<Vec<f32>> = a.iter().map(num).collect();
                xs.map(|x| [x[0], x[1], x[2]])
            }
            other => num(other).map(|x| [x; 3]),
        };
        match v {
            Some(v) if v.iter().all(|x| x.is_finite()) => params[i] = v,
            // `Kd = nan` was "must be a number or three numbers": it is a number.
            Some(_) => {
                let numbers = match value.get_ref() {
                    toml::Value::Array(a) => a.clone(),
                    other => vec![other.clone()],
                };
                let first = numbers.iter().filter_map(|n| n.as_float()).find(|f| !(*f as f32).is_finite()).unwrap_or(f64::NAN);
                let why = if first.is_finite() { format!(": {first:e} is beyond ±3.4028235e38, so infinite in binary32") } else { format!(", not {first}") };
                return ctx.err(span, format!("material `{mat_name}`: parameter `{pname}` must be finite{why}"));
            }
            None => {
                let want = if is_float { "a number" } else { "a number or three numbers [r, g, b]" };
                return ctx.err(span, format!("material `{mat_name}`: parameter `{pname}` must be {want}"));
            }
        }
    }
    Ok(params)
}

/// The smallest |determinant| of a shape's transform (`matrix`, or `scale`'s product): the
/// normals go through the inverse transpose, which a determinant that is 0 in binary32 (that
/// of `scale = 1e-30`) leaves without a finite value.
const MIN_DETERMINANT: f32 = 1e-20;

fn transform_of(ctx: &Ctx, span: std::ops::Range<usize>, s: &file::ShapeSection) -> Result<Mat4, SceneError> {
    if let Some(m) = s.matrix {
        if s.translate.is_some() || s.rotate.is_some() || s.scale.is_some() {
            return ctx.err(span, "give either `matrix` or `translate`/`rotate`/`scale`, not both");
        }
        let m = Mat4::from_cols_array_2d(&m).transpose();
        if !m.is_finite() || m.determinant().abs() < MIN_DETERMINANT {
            return ctx.err(span, "`matrix` must be finite and invertible");
        }
        return Ok(m);
    }
    let t = Vec3::from_array(s.translate.unwrap_or([0.0; 3]));
    let r = match &s.rotate {
        Some(r) => {
            let axis = Vec3::from_array(r.axis);
            if !(axis.length() > 0.0) || !axis.is_finite() || !r.angle.is_finite() {
                return ctx.err(span, "`rotate.axis` must be a non-zero vector and `rotate.angle` finite");
            }
            Quat::from_axis_angle(axis.normalize(), r.angle.to_radians())
        }
        None => Quat::IDENTITY,
    };
    let sc = match s.scale {
        Some(file::Scale::Uniform(k)) => Vec3::splat(k),
        Some(file::Scale::Axes(a)) => Vec3::from_array(a),
        None => Vec3::ONE,
    };
    if !t.is_finite() || !sc.is_finite() {
        return ctx.err(span, "`translate` and `scale` must be finite");
    }
    if sc.x == 0.0 || sc.y == 0.0 || sc.z == 0.0 {
        return ctx.err(span, "`scale` must be non-zero on every axis");
    }
    // As for `matrix`: `scale = 1e-30` is non-zero, but its determinant (1e-90) is 0 in
    // binary32 and the normals' inverse transpose is not finite. It used to be called zero.
    let det = sc.x as f64 * sc.y as f64 * sc.z as f64;
    if det.abs() < MIN_DETERMINANT as f64 {
        return ctx.err(span, format!("`scale` is too small: the product of its axes, {det:.1e}, is below {MIN_DETERMINANT:e}, the smallest determinant a transform may have (as for `matrix`)"));
    }
    Ok(Mat4::from_scale_rotation_translation(sc, r, t))
}

fn build_shape(ctx: &Ctx, k: usize, section: &Spanned<file::ShapeSection>, material_index: &HashMap<String, u32>) -> Result<Shape, SceneError> {
    let span = section.span();
    let s = section.get_ref();
    let name = s.name.clone().unwrap_or_else(|| format!("shape {} ({})", k + 1, s.kind));
    let material = match &s.material {
        Some(m) => match material_index.get(m) {
            Some(&i) => i,
            None => return ctx.err(span, format!("{name}: no material named `{m}` (define it as [materials.{m}])")),
        },
        None => return ctx.err(span, format!("{name}: a shape needs a `material`")),
    };
    if let Some(e) = s.emission {
        if !finite3(e) || e.iter().any(|&x| x < 0.0) {
            return ctx.err(span, format!("{name}: `emission` must be finite and non-negative"));
        }
    }
    let not_for = |keys: &[(&str, bool)]| -> Result<(), SceneError> {
        for (key, present) in keys {
            if *present {
                return ctx.err(span.clone(), format!("{name}: key `{key}` does not apply to a shape of type `{}`", s.kind));
            }
        }
        Ok(())
    };
    if s.kind != ShapeKind::Fur {
        for (key, present) in [("strands", s.strands.is_some()), ("length", s.length.is_some()), ("width", s.width.is_some()), ("segments", s.segments.is_some()), ("droop", s.droop.is_some())] {
            if present {
                return ctx.err(span.clone(), format!("{name}: key `{key}` applies only to a shape of type `fur`"));
            }
        }
    }
    if s.kind != ShapeKind::Generated {
        for (key, present) in [("object", s.object.is_some()), ("detail", s.detail.is_some()), ("seed", s.seed.is_some())] {
            if present {
                return ctx.err(span.clone(), format!("{name}: key `{key}` applies only to a shape of type `generated`"));
            }
        }
    }
    let has_transform = s.translate.is_some() || s.rotate.is_some() || s.scale.is_some() || s.matrix.is_some();
    let geometry = match &s.kind {
        ShapeKind::Obj => {
            not_for(&[("corners", s.corners.is_some()), ("center", s.center.is_some()), ("radius", s.radius.is_some())])?;
            let Some(f) = &s.file else { return ctx.err(span, format!("{name}: an `obj` shape needs a `file`")) };
            let mut m = mesh::load_obj(&ctx.input(f)).or_else(|e| ctx.err(span.clone(), e))?;
            m.transform(&transform_of(ctx, span.clone(), s)?);
            Geometry::Mesh(m)
        }
        ShapeKind::Fur => {
            not_for(&[("corners", s.corners.is_some()), ("center", s.center.is_some()), ("radius", s.radius.is_some())])?;
            let Some(f) = &s.file else { return ctx.err(span, format!("{name}: a `fur` shape needs the base mesh `file`")) };
            let mut base = mesh::load_obj(&ctx.input(f)).or_else(|e| ctx.err(span.clone(), e))?;
            base.transform(&transform_of(ctx, span.clone(), s)?);
            let params = fur::FurParams {
                strands: s.strands.unwrap_or(10_000),
                length: s.length.unwrap_or(0.05),
                width: s.width.unwrap_or(0.002),
                segments: s.segments.unwrap_or(4),
                droop: s.droop.unwrap_or(0.3),
                seed: k as u64,
            };
            let ok = params.strands > 0 && params.strands <= 20_000_000 && params.length > 0.0 && params.length.is_finite() && params.width > 0.0 && params.width.is_finite() && (1..=64).contains(&params.segments) && params.droop.is_finite();
            if !ok {
                return ctx.err(span, format!("{name}: fur needs 1..=20,000,000 `strands`, positive `length` and `width`, 1..=64 `segments` and a finite `droop`"));
            }
            // Each strand is a ribbon: 2 (segments + 1) vertices (position, normal) and
            // 2 segments triangles (indices, and the BVH build's bytes each).
            let per_strand = 2 * (params.segments as u128 + 1) * 24 + 2 * params.segments as u128 * (12 + BUILD_BYTES_PER_PRIMITIVE as u128);
            ctx.fits(span.clone(), format!("{name}: {} fur strands of {} segments", params.strands, params.segments), params.strands as u128 * per_strand)?;
            Geometry::Mesh(fur::grow(&base, &params))
        }
        ShapeKind::Generated => {
            not_for(&[("file", s.file.is_some()), ("corners", s.corners.is_some()), ("center", s.center.is_some()), ("radius", s.radius.is_some())])?;
            let mut m = build_generated(ctx, span.clone(), &name, s)?;
            m.transform(&transform_of(ctx, span.clone(), s)?);
            Geometry::Mesh(m)
        }
        ShapeKind::Quad => {
            not_for(&[("file", s.file.is_some()), ("center", s.center.is_some()), ("radius", s.radius.is_some())])?;
            let Some(c) = s.corners else { return ctx.err(span, format!("{name}: a `quad` needs `corners` (or use type `rectangle` with a transform)")) };
            if !c.iter().all(|v| finite3(*v)) {
                return ctx.err(span, format!("{name}: `corners` must be finite"));
            }
            let mut m = Mesh::quad(c.map(Vec3::from_array));
            if has_transform {
                m.transform(&transform_of(ctx, span.clone(), s)?);
            }
            Geometry::Mesh(m)
        }
        ShapeKind::Rectangle | ShapeKind::Box => {
            not_for(&[("file", s.file.is_some()), ("corners", s.corners.is_some()), ("center", s.center.is_some()), ("radius", s.radius.is_some())])?;
            let mut m = if s.kind == ShapeKind::Box { Mesh::cube() } else { Mesh::rectangle() };
            m.transform(&transform_of(ctx, span.clone(), s)?);
            Geometry::Mesh(m)
        }
        ShapeKind::Sphere => {
            not_for(&[("file", s.file.is_some()), ("corners", s.corners.is_some()), ("rotate", s.rotate.is_some()), ("scale", s.scale.is_some()), ("matrix", s.matrix.is_some())])?;
            let c = Vec3::from_array(s.center.unwrap_or([0.0; 3])) + Vec3::from_array(s.translate.unwrap_or([0.0; 3]));
            let r = s.radius.unwrap_or(1.0);
            if !(r > 0.0 && r.is_finite()) || !c.is_finite() {
                return ctx.err(span, format!("{name}: a sphere needs a finite `center` and a positive `radius`"));
            }
            Geometry::Sphere(Sphere { center: c, radius: r })
        }
        ShapeKind::Unknown(other) => return ctx.err(span, format!("{name}: unknown shape type `{other}` (expected obj, quad, rectangle, box, sphere, fur or generated)")),
    };
    let reach = geometry.max_abs_coordinate();
    if !(reach <= MAX_COORDINATE) {
        let from = s.file.as_ref().map_or(String::new(), |f| format!(" (from {})", ctx.resolve(f).display()));
        return ctx.err(span, format!("{name}: the geometry{from} reaches coordinate {reach:e}, outside the supported range of ±{MAX_COORDINATE:e}"));
    }
    Ok(Shape { name, geometry, material, emission: s.emission.map(Vec3::from_array) })
}

/// Counts a shader's textures as held by the scene (each was checked against the budget before
/// it was decoded).
fn hold_textures(ctx: &Ctx, span: std::ops::Range<usize>, material: &str, shader: &JitShader) -> Result<(), SceneError> {
    let bytes: usize = shader.shader().textures.iter().map(|t| t.memory_bytes()).sum();
    if bytes == 0 {
        return Ok(());
    }
    ctx.hold(span, format!("material `{material}`: the textures of {}", shader.shader().file), bytes as u128)
}

/// What a shape's geometry holds, and its primitives at the BVH build's peak.
fn geometry_bytes(geometry: &Geometry) -> u128 {
    geometry.memory_bytes() as u128 + geometry.primitive_count() as u128 * BUILD_BYTES_PER_PRIMITIVE as u128
}

/// A `generated` shape's mesh in object space, its keys checked (`object` required, `detail`
/// in range, the triangles within the memory budget) before anything is made.
fn build_generated(ctx: &Ctx, span: std::ops::Range<usize>, name: &str, s: &file::ShapeSection) -> Result<Mesh, SceneError> {
    let kinds = generated::Object::NAMES.join(", ");
    let object = match s.object.as_deref() {
        Some(o) => generated::Object::parse(o).map_or_else(|| ctx.err(span.clone(), format!("{name}: unknown generated `object` `{o}` (expected one of {kinds})")), Ok)?,
        None => return ctx.err(span, format!("{name}: a `generated` shape needs an `object` ({kinds})")),
    };
    let detail = s.detail.unwrap_or(64);
    let range = generated::DETAIL_RANGE;
    if !range.contains(&detail) {
        return ctx.err(span, format!("{name}: `detail` = {detail}: must be between {} and {}", range.start(), range.end()));
    }
    // Per triangle: its indices and the BVH build's bytes; per vertex: position, normal, uv.
    let bytes = generated::triangle_count(object, detail) as u128 * (12 + BUILD_BYTES_PER_PRIMITIVE as u128) + generated::vertex_count(detail) as u128 * 32;
    ctx.fits(span.clone(), format!("{name}: a generated {} of detail {detail}", object.name()), bytes)?;
    Ok(generated::generate(&generated::GeneratedParams { object, detail, seed: s.seed.unwrap_or(0) }))
}

fn build_light(ctx: &Ctx, section: &Spanned<file::LightSection>) -> Result<Light, SceneError> {
    let span = section.span();
    let l = section.get_ref();
    let need3 = |key: &str, v: Option<[f32; 3]>| -> Result<Vec3, SceneError> {
        match v {
            Some(v) if finite3(v) => Ok(Vec3::from_array(v)),
            Some(_) => ctx.err(span.clone(), format!("light `{}`: `{key}` must be finite", l.kind)),
            None => ctx.err(span.clone(), format!("light `{}` needs `{key}`", l.kind)),
        }
    };
    // Emitted power, like a shape's `emission`: finite and never negative.
    let power3 = |key: &str, v: Option<[f32; 3]>| -> Result<Vec3, SceneError> {
        let v = need3(key, v)?;
        if v.min_element() < 0.0 {
            return ctx.err(span.clone(), format!("light `{}`: `{key}` must be finite and non-negative", l.kind));
        }
        Ok(v)
    };
    let unused = |keys: &[(&str, bool)]| -> Result<(), SceneError> {
        for (key, present) in keys {
            if *present {
                return ctx.err(span.clone(), format!("key `{key}` does not apply to a light of type `{}`", l.kind));
            }
        }
        Ok(())
    };
    match &l.kind {
        LightKind::Point => {
            unused(&[("direction", l.direction.is_some()), ("irradiance", l.irradiance.is_some()), ("file", l.file.is_some()), ("scale", l.scale.is_some())])?;
            Ok(Light::Point { position: need3("position", l.position)?, intensity: power3("intensity", l.intensity)? })
        }
        LightKind::Sun => {
            unused(&[("position", l.position.is_some()), ("intensity", l.intensity.is_some()), ("file", l.file.is_some()), ("scale", l.scale.is_some())])?;
            let d = need3("direction", l.direction)?;
            if !(d.length() > 0.0) {
                return ctx.err(span, "light `sun`: `direction` must be non-zero");
            }
            Ok(Light::Sun { direction: d.normalize(), irradiance: power3("irradiance", l.irradiance)? })
        }
        LightKind::Environment => {
            unused(&[("position", l.position.is_some()), ("intensity", l.intensity.is_some()), ("direction", l.direction.is_some()), ("irradiance", l.irradiance.is_some())])?;
            let Some(f) = &l.file else { return ctx.err(span, "light `environment` needs a `file` (a lat-long EXR)") };
            let scale = l.scale.unwrap_or(1.0);
            if !(scale >= 0.0 && scale.is_finite()) {
                return ctx.err(span, "light `environment`: `scale` must be a non-negative number");
            }
            let env = EnvMap::load_within(&ctx.input(f), scale, ctx.remaining()).or_else(|e| ctx.err(span.clone(), texture_error_message(&e, &ctx.budget)))?;
            ctx.hold(span, format!("the environment map {}", f), env.memory_bytes() as u128)?;
            Ok(Light::Environment(env))
        }
        LightKind::Unknown(other) => ctx.err(span, format!("unknown light type `{other}` (expected point, sun or environment; area lights are shapes with `emission`)")),
    }
}
