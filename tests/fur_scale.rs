//! The paper-scale fur scene (scenes/fur-10m.toml) at a reduced density: the generator gives
//! the same triangles for the same scene and the count the scene's comment states, and the
//! geometry of a large scene (the compact layout of `accel`, fur quads as one primitive) stays
//! within the bytes per triangle that the 10M-triangle scene's 2 GB target allows.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::Vec3;
use shadecut::render::geometry::accel::Accel;
use shadecut::render::geometry::{Geometry, Shape, fur, mesh};
use shadecut::render::scene::{Overrides, Scene};
use shadecut::render::stats::Stats;

/// The heap in use and its peak since the last [`Counting::reset_peak`].
struct Counting {
    now: AtomicUsize,
    peak: AtomicUsize,
}

impl Counting {
    fn reset_peak(&self) -> usize {
        let now = self.now.load(Ordering::SeqCst);
        self.peak.store(now, Ordering::SeqCst);
        now
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = self.now.fetch_add(layout.size(), Ordering::SeqCst) + layout.size();
            self.peak.fetch_max(now, Ordering::SeqCst);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        self.now.fetch_sub(layout.size(), Ordering::SeqCst);
    }
}

#[global_allocator]
static HEAP: Counting = Counting { now: AtomicUsize::new(0), peak: AtomicUsize::new(0) };

/// The heap counts are process-wide: the tests that read them take turns.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// scenes/fur-10m.toml with `strands` fur strands, its relative paths made absolute, in a
/// temp dir.
fn scaled_fur_scene(dir: &Path, strands: u32) -> PathBuf {
    let scenes = common::root().join("scenes");
    let text = std::fs::read_to_string(scenes.join("fur-10m.toml")).expect("scenes/fur-10m.toml");
    assert!(text.contains("strands = 1250000\n"), "scenes/fur-10m.toml no longer has 1,250,000 strands: update this test and the scene's comment");
    let text = text
        .replace("strands = 1250000\n", &format!("strands = {strands}\n"))
        .replace("\"../shaders/", &format!("\"{}/", common::root().join("shaders").display()))
        .replace("\"meshes/", &format!("\"{}/", scenes.join("meshes").display()))
        .replace("\"env/", &format!("\"{}/", scenes.join("env").display()));
    let path = dir.join(format!("fur-{strands}.toml"));
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    path
}

/// The scene's triangles: their count, bounding box, and a hash of every vertex and index.
fn summary(scene: &Scene) -> (u64, Vec3, Vec3, u64) {
    let (mut triangles, mut lo, mut hi, mut hash) = (0u64, Vec3::INFINITY, Vec3::NEG_INFINITY, 0xcbf2_9ce4_8422_2325u64);
    for shape in &scene.accel.shapes {
        let Geometry::Mesh(m) = &shape.geometry else { continue };
        triangles += m.indices.len() as u64;
        for p in &m.positions {
            (lo, hi) = (lo.min(*p), hi.max(*p));
        }
        let words = m.positions.iter().flat_map(|v| v.to_array().map(f32::to_bits)).chain(m.uvs.iter().flat_map(|t| t.to_array().map(f32::to_bits))).chain(m.indices.iter().flatten().copied());
        hash = words.fold(hash, |h, w| (h ^ w as u64).wrapping_mul(0x0100_0000_01b3));
    }
    (triangles, lo, hi, hash)
}

#[test]
fn the_fur_scene_has_its_stated_triangles_the_same_on_every_load() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = common::render_temp_dir("fur-scale");
    let load = |strands| {
        let path = scaled_fur_scene(&dir, strands);
        Scene::load(&path, &Overrides::default(), &mut Stats::default()).unwrap_or_else(|e| panic!("{e}"))
    };
    let (first, second) = (summary(&load(20_000)), summary(&load(20_000)));
    // What `--stats` reports, and Table 1's triangles column reads (scripts/table1.sh): the
    // triangles, not the BVH's primitives (in a scene above the inline layout's size, a fur
    // ribbon segment's two triangles are one primitive).
    let mut stats = Stats::default();
    let scene = Scene::load(&scaled_fur_scene(&dir, 20_000), &Overrides::default(), &mut stats).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(stats.counts.triangles, Some(first.0), "counts.triangles");
    let compact = Accel::build_compact(scene.accel.shapes.clone());
    assert_eq!(compact.triangle_count() as u64, first.0, "the compact layout's triangles");
    assert_eq!(compact.primitive_count() as u64, first.0 - 4 * 20_000, "the compact layout: a primitive per fur ribbon segment");
    assert_eq!(first, second, "the same scene loaded twice");
    // The comment's count: 8 triangles a strand (4 segments), the bunny's 3,674 and the
    // ground's 2; at 1,250,000 strands that is 10,003,676.
    let bunny = mesh::load_obj(&common::root().join("scenes/meshes/bunny.obj")).expect("bunny").indices.len() as u64;
    assert_eq!(bunny + 2 + 8 * 1_250_000, 10_003_676, "the scene's comment");
    assert_eq!(first.0, bunny + 2 + 8 * 20_000);
    // Another density grows other strands on the same body: the ground bounds the scene.
    let other = summary(&load(20_001));
    assert_eq!(other.0, first.0 + 8);
    assert_ne!(other.3, first.3);
    assert_eq!((other.1, other.2), (first.1, first.2), "the ground plane spans the scene");
}

/// `VmRSS` or `VmHWM` of this process, in bytes.
fn status_bytes(key: &str) -> usize {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = status.lines().find(|l| l.starts_with(key)).unwrap_or_else(|| panic!("no {key} in /proc/self/status"));
    line.split_whitespace().nth(1).and_then(|kb| kb.parse::<usize>().ok()).expect("a size in kB") * 1024
}

/// Grows 100,000 strands on the bunny and builds the compact layout in this process, which is
/// fresh (see below); prints the resident bytes a triangle kept and at the peak.
fn measure_compact_fur() {
    let mut body = mesh::load_obj(&common::root().join("scenes/meshes/bunny.obj")).expect("bunny");
    body.transform(&glam::Mat4::from_scale(Vec3::splat(0.1)));
    let params = fur::FurParams { strands: 100_000, length: 0.045, width: 0.0015, segments: 4, droop: 0.35, seed: 2 };
    // The thread pool the build uses is started first: its stacks are not the geometry's.
    rayon::join(|| (), || ());
    // Start the peak (VmHWM) over from what is resident now (Linux: clear_refs 5).
    std::fs::write("/proc/self/clear_refs", "5").expect("reset the resident peak");
    let (rss_before, heap_before) = (status_bytes("VmRSS:"), HEAP.reset_peak());
    let fur = fur::grow(&body, &params);
    let triangles = fur.indices.len();
    let shapes = vec![Shape { name: "fur".into(), geometry: Geometry::Mesh(fur), material: 0, emission: None }];
    let accel = Accel::build_compact(shapes);
    let per = |bytes: usize| bytes as f64 / triangles as f64;
    let kept = per(status_bytes("VmRSS:") - rss_before);
    let peak = per(status_bytes("VmHWM:") - rss_before);
    let heap_kept = per(HEAP.now.load(Ordering::SeqCst) - heap_before);
    assert_eq!(accel.primitive_count() * 2, triangles, "a ribbon segment's two triangles are one primitive");
    println!("MEASURED kept={kept:.2} peak={peak:.2} heap_kept={heap_kept:.2} counted={:.2} triangles={triangles}", per(accel.memory_bytes()));
}

#[test]
fn large_scene_geometry_fits_the_10m_scenes_memory_target() {
    if std::env::var_os("SHADECUT_FUR_MEASURE").is_some() {
        return measure_compact_fur();
    }
    // Resident memory is measured in a process of its own: in this one, the other tests'
    // freed memory would be reused and hide what the build needs.
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let me = std::env::current_exe().expect("the test binary");
    let child = std::process::Command::new(me)
        .args(["--exact", "large_scene_geometry_fits_the_10m_scenes_memory_target", "--nocapture", "--test-threads", "1"])
        .env("SHADECUT_FUR_MEASURE", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run the measurement");
    let out = common::wait_within(child, 120, "the compact fur measurement");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "the measurement failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let line = stdout.lines().find_map(|l| l.find("MEASURED").map(|at| &l[at..])).unwrap_or_else(|| panic!("no measurement in:\n{stdout}"));
    eprintln!("compact fur geometry, bytes a triangle: {line}");
    let value = |key: &str| -> f64 { line.split_whitespace().find_map(|w| w.strip_prefix(key)).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("no {key} in {line}")) };
    let (kept, peak, heap_kept, counted) = (value("kept="), value("peak="), value("heap_kept="), value("counted="));
    // The 10M scene's target is 2 GB for the whole render: 200 bytes a triangle for
    // everything. Geometry may keep 60 of them (the light tree, VPLs, film and gather points
    // take the rest during the render) and use 160 at the build's peak, before the render
    // allocates anything.
    // Kept is what the heap holds when the build is done (resident memory also counts freed
    // pages the allocator keeps for reuse).
    assert!(heap_kept <= 60.0, "{heap_kept:.1} bytes a triangle kept ({kept:.1} resident)");
    assert!(peak <= 160.0, "{peak:.1} bytes a triangle at the build's peak");
    // What `--stats` reports (counts.geometry_bytes) is what the heap holds, within 10%.
    assert!((counted - heap_kept).abs() <= 0.1 * heap_kept, "memory_bytes {counted:.1} against the heap's {heap_kept:.1} bytes a triangle");
}
