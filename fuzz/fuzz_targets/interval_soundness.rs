//! bytes -> random well-typed shader -> JIT s1 inside the JIT's s2/s3 bounds (and = interp).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    if let Err(e) = shadecut::testkit::fuzzing::interval_soundness(data, &dir) {
        panic!("{e}");
    }
});
