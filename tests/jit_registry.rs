//! Hot swap: reloading a shader while other threads evaluate it, including a reload with a
//! syntax error (the previous version keeps answering), and freeing of old versions.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Weak};

use shadecut::abi::PointInputs;
use shadecut::jit::registry::{RegistryError, ShaderRegistry};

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
    let calls = Arc::new(AtomicUsize::new(0));
    let seen_3 = Arc::new(AtomicBool::new(false));
    let workers: Vec<_> = (0..3)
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
        while calls.load(Ordering::Relaxed) < start + n {
            std::thread::yield_now();
        }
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
    while !seen_3.load(Ordering::Relaxed) {
        std::thread::yield_now();
    }
    stop.store(true, Ordering::Relaxed);
    for w in workers {
        w.join().expect("no worker saw a wrong value");
    }
    // Version 1 is gone (its code freed) once no caller holds it.
    assert!(first.upgrade().is_none(), "the first version is still alive");
    assert!(matches!(registry.reload(&dir.join("missing.sl")), Err(RegistryError::NotLoaded(_))));
    let _ = std::fs::remove_dir_all(&dir);
}
