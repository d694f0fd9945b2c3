//! Hot swap: reloading a shader while other threads evaluate it, including a reload with a
//! syntax error (the previous version keeps answering), and freeing of old versions;
//! concurrent reloads of one path, and concurrent first use of a shader's s2 and s3.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Weak};
use std::time::{Duration, Instant};

use shadecut::abi::{BoxInputs, PointInputs, Variant};
use shadecut::compile::compile_file;
use shadecut::jit::JitShader;
use shadecut::jit::registry::{RegistryError, ShaderRegistry};
use shadecut_runtime::Interval;

/// How long any wait for the workers may take before the test fails instead of hanging.
const DEADLINE: Duration = Duration::from_secs(60);

/// Spins until `done()` holds, failing with `what` after [`DEADLINE`].
#[track_caller]
fn wait_until(what: &str, done: impl Fn() -> bool) {
    let deadline = Instant::now() + DEADLINE;
    while !done() {
        assert!(Instant::now() < deadline, "gave up after {DEADLINE:?} waiting for {what}");
        std::thread::yield_now();
    }
}

/// Tells the workers to stop when dropped, so a failing assertion does not leave them spinning.
struct StopOnDrop(Arc<AtomicBool>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

fn source(value: f32) -> String {
    format!("color hot(float gain = 1)\n{{\n    return color({value:?}) * gain * max(dot(N, L), 0);\n}}\n")
}

#[test]
fn reload_swaps_for_new_callers_and_keeps_the_old_on_errors() {
    let dir = std::env::temp_dir().join(format!("shadecut-registry-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hot.sl");
    std::fs::write(&path, source(1.0)).unwrap();

    let registry = Arc::new(ShaderRegistry::new());
    let slot = registry.load(&path).unwrap();
    let first: Weak<_> = Arc::downgrade(&slot.current());
    let stop = Arc::new(AtomicBool::new(false));
    let _stop_workers = StopOnDrop(stop.clone());
    let calls = Arc::new(AtomicUsize::new(0));
    let seen_3 = Arc::new(AtomicBool::new(false));
    // One worker evaluates while this thread reloads: two threads, the machine's core count.
    let workers: Vec<_> = (0..1)
        .map(|_| {
            let (slot, stop, calls, seen_3) = (slot.clone(), stop.clone(), calls.clone(), seen_3.clone());
            std::thread::spawn(move || {
                let x = PointInputs::default();
                while !stop.load(Ordering::Relaxed) {
                    let shader = slot.current();
                    for _ in 0..100 {
                        let v = shader.eval(&x, &[[1.0; 3]]);
                        assert!(v == [1.0; 3] || v == [2.0; 3] || v == [3.0; 3], "a torn or unknown version answered: {v:?}");
                        if v == [3.0; 3] {
                            seen_3.store(true, Ordering::Relaxed);
                        }
                        calls.fetch_add(1, Ordering::Relaxed);
                    }
                }
            })
        })
        .collect();

    let wait_calls = |n: usize| {
        let start = calls.load(Ordering::Relaxed);
        wait_until(&format!("{n} more calls (a worker died or hangs?)"), || calls.load(Ordering::Relaxed) >= start + n);
    };
    wait_calls(1000);
    std::fs::write(&path, source(2.0)).unwrap();
    registry.reload(&path).unwrap();
    wait_calls(1000);
    assert_eq!(slot.current().eval(&PointInputs::default(), &[[1.0; 3]]), [2.0; 3]);

    // A syntax error: reload fails with diagnostics, version 2 keeps answering.
    std::fs::write(&path, "color hot(\n{\n    return color(1;\n}\n").unwrap();
    match registry.reload(&path) {
        Err(RegistryError::Compile(e)) => {
            assert!(!e.diagnostics.is_empty());
            assert!(e.render(false).contains("hot.sl:"), "{}", e.render(false));
        }
        other => panic!("expected a compile error, got {other:?}"),
    }
    wait_calls(1000);
    assert_eq!(registry.get(&path).unwrap().eval(&PointInputs::default(), &[[1.0; 3]]), [2.0; 3]);

    std::fs::write(&path, source(3.0)).unwrap();
    registry.reload(&path).unwrap();
    wait_until("a worker to see version 3 after the reload", || seen_3.load(Ordering::Relaxed));
    stop.store(true, Ordering::Relaxed);
    for w in workers {
        w.join().expect("no worker saw a wrong value");
    }
    // Version 1 is gone (its code freed) once no caller holds it.
    assert!(first.upgrade().is_none(), "the first version is still alive");
    assert!(matches!(registry.reload(&dir.join("missing.sl")), Err(RegistryError::NotLoaded(_))));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A barrier for two threads that a panicking thread breaks: a thread waiting at it (or
/// arriving later) then panics too, so a panic fails the test instead of leaving the other
/// thread waiting forever (std's `Barrier` has no such state).
struct Barrier {
    /// (threads waiting, generation, broken)
    state: std::sync::Mutex<(usize, u64, bool)>,
    released: std::sync::Condvar,
}

impl Barrier {
    fn new() -> Barrier {
        Barrier { state: std::sync::Mutex::new((0, 0, false)), released: std::sync::Condvar::new() }
    }

    /// Waits for the other thread; panics if it panicked (before or while this one waits).
    fn wait(&self) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        assert!(!s.2, "the other thread panicked: this one stops at the barrier");
        s.0 += 1;
        if s.0 == 2 {
            s.0 = 0;
            s.1 += 1;
            self.released.notify_all();
            return;
        }
        let generation = s.1;
        let s = self.released.wait_while(s, |s| s.1 == generation && !s.2).unwrap_or_else(|e| e.into_inner());
        assert!(s.1 != generation, "the other thread panicked while this one waited at the barrier");
    }

    fn break_it(&self) {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).2 = true;
        self.released.notify_all();
    }
}

/// Breaks the barrier when dropped by a panicking thread.
struct BreakOnPanic<'a>(&'a Barrier);

impl Drop for BreakOnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.break_it();
        }
    }
}

/// Runs `f(0)` on a new thread and `f(1)` on this one, released together by a barrier: two
/// threads, the machine's core count. A panic on either thread fails the test (the other
/// thread's next barrier panics instead of waiting).
fn on_two_threads<T: Send + 'static>(f: impl Fn(usize, &Barrier) -> T + Send + Sync + 'static) -> [T; 2] {
    let f = Arc::new(f);
    let barrier = Arc::new(Barrier::new());
    let other = {
        let (f, barrier) = (f.clone(), barrier.clone());
        std::thread::spawn(move || {
            let _guard = BreakOnPanic(&barrier);
            f(0, &barrier)
        })
    };
    let mine = {
        let _guard = BreakOnPanic(&barrier);
        f(1, &barrier)
    };
    [other.join().expect("the other thread panicked"), mine]
}

#[test]
fn concurrent_reloads_of_one_path_leave_one_live_version() {
    let dir = std::env::temp_dir().join(format!("shadecut-registry-race-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (path, fresh) = (dir.join("hot.sl"), dir.join("fresh.sl"));
    std::fs::write(&path, source(1.0)).unwrap();
    std::fs::write(&fresh, source(5.0)).unwrap();
    let registry = Arc::new(ShaderRegistry::new());
    let slot = registry.load(&path).unwrap();
    let initial = Arc::downgrade(&slot.current());
    const RELOADS: usize = 8;
    let results = on_two_threads({
        let (registry, path, fresh) = (registry.clone(), path.clone(), fresh.clone());
        move |_, barrier| {
            barrier.wait();
            // Both threads load a path nobody has loaded yet: they must end up sharing one slot.
            let fresh_slot = registry.load(&fresh).unwrap();
            let mut versions = Vec::new();
            let mut last = None;
            for _ in 0..RELOADS {
                let v = registry.reload(&path).unwrap_or_else(|e| panic!("a concurrent reload failed: {e}"));
                assert_eq!(v.eval(&PointInputs::default(), &[[1.0; 3]]), [1.0; 3]);
                versions.push(Arc::downgrade(&v));
                last = Some(v);
            }
            (fresh_slot, versions, last.unwrap())
        }
    });
    let [(fresh_a, versions_a, last_a), (fresh_b, versions_b, last_b)] = results;
    assert!(Arc::ptr_eq(&fresh_a.current(), &fresh_b.current()), "two threads loading one path got two slots");
    assert_eq!(fresh_a.current().eval(&PointInputs::default(), &[[1.0; 3]]), [5.0; 3]);
    let mut paths = registry.paths();
    paths.sort();
    assert_eq!(paths.len(), 2, "{paths:?}");

    // The slot holds the version swapped in last, which is one of the threads' last reloads.
    let current = slot.current();
    assert!(Arc::ptr_eq(&current, &last_a) || Arc::ptr_eq(&current, &last_b), "the current version is none of the last reloads");
    assert!(Arc::ptr_eq(&current, &registry.get(&path).unwrap()));
    drop((last_a, last_b));
    // Every other version, and the initial one, is freed.
    let alive: Vec<_> = versions_a.iter().chain(&versions_b).filter_map(Weak::upgrade).collect();
    assert_eq!(alive.len(), 1, "{} of {} versions are still alive", alive.len(), 2 * RELOADS);
    assert!(Arc::ptr_eq(&alive[0], &current));
    assert!(initial.upgrade().is_none(), "the initial version is still alive");

    // After the race, a reload still swaps in what is on disk.
    std::fs::write(&path, source(2.0)).unwrap();
    registry.reload(&path).unwrap();
    assert_eq!(slot.current().eval(&PointInputs::default(), &[[1.0; 3]]), [2.0; 3]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Boxes around a few shading points: the light direction for s2, every input for s3.
fn boxes() -> Vec<BoxInputs> {
    let w = |v: [f32; 3], r: f32| v.map(|c| Interval::new(c - r, c + r));
    [([0.6, 0.0, 0.8], 0.05), ([0.0, 0.6, 0.8], 0.2), ([-0.3, 0.3, 0.9], 0.4)]
        .iter()
        .map(|&(l, r)| {
            let x = PointInputs { l, n: [0.0, 0.0, 1.0], ng: [0.0, 0.0, 1.0], i: [0.3, 0.1, -0.9], ..PointInputs::default() };
            BoxInputs { l: w(l, r), n: w(x.n, r / 4.0), i: w(x.i, r / 4.0), ..BoxInputs::from_point(&x) }
        })
        .collect()
}

type Bounds = Vec<([u32; 3], [u32; 3])>;

fn bits(b: ([f32; 3], [f32; 3])) -> ([u32; 3], [u32; 3]) {
    (b.0.map(f32::to_bits), b.1.map(f32::to_bits))
}

/// s2 then s3 over [`boxes`], each variant's first call racing the other thread's.
fn bound_all(shader: &JitShader, barrier: Option<&Barrier>) -> (Bounds, Bounds) {
    let params = shader.shader().default_params();
    let run = |variant: Variant| -> Bounds {
        if let Some(b) = barrier {
            b.wait();
        }
        boxes().iter().map(|b| bits(shader.bounds(variant, b, &params).unwrap_or_else(|e| panic!("{e}")))).collect()
    };
    (run(Variant::S2), run(Variant::S3))
}

#[test]
fn first_use_of_bounding_variants_from_two_threads_compiles_each_once() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/phong.sl");
    let compile = || JitShader::new(compile_file(&file).unwrap_or_else(|e| panic!("{e}"))).unwrap_or_else(|e| panic!("{e}"));
    let expected = bound_all(&compile(), None);
    let shader = Arc::new(compile());
    for v in [Variant::S2, Variant::S3] {
        assert_eq!((shader.compile_count(v), shader.stats(v)), (0, None), "{v:?} is compiled lazily");
    }
    let [a, b] = on_two_threads({
        let shader = shader.clone();
        move |_, barrier| bound_all(&shader, Some(barrier))
    });
    assert_eq!(a, b, "the two threads got different bounds");
    assert_eq!(a, expected, "the racing threads' bounds differ from a single thread's");
    for v in [Variant::S2, Variant::S3] {
        assert_eq!(shader.compile_count(v), 1, "{v:?} compiled more than once");
        assert!(shader.stats(v).is_some_and(|s| s.code_size > 0), "{v:?} has no statistics");
    }
    assert!(a.0.iter().zip(&a.1).any(|(s2, s3)| s2 != s3), "s2 and s3 agree on every box: the test cannot tell them apart");
}

/// A thread that panics between two barriers fails the run instead of leaving the other one
/// waiting at the second barrier forever (std's `Barrier` would): a panic on either thread
/// makes `on_two_threads` panic, well within the deadline.
#[test]
fn a_panic_on_one_thread_fails_the_other_at_its_barrier_instead_of_deadlocking() {
    for panicking in [0, 1] {
        let (send, receive) = std::sync::mpsc::channel();
        // This thread only waits: the run itself is the helper's and on_two_threads' one.
        std::thread::spawn(move || {
            let run = std::panic::catch_unwind(|| {
                on_two_threads(move |k, barrier| {
                    barrier.wait();
                    assert_ne!(k, panicking, "the deliberate panic of this test");
                    barrier.wait();
                    k
                })
            });
            let _ = send.send(run.is_err());
        });
        match receive.recv_timeout(DEADLINE) {
            Ok(failed) => assert!(failed, "thread {panicking} panicked but on_two_threads returned"),
            Err(_) => panic!("thread {panicking} panicked and the other still waits at its barrier after {DEADLINE:?}"),
        }
    }
}
