//! Arbitrary bytes as a scene file (with a small OBJ and image beside it): it loads or fails
//! with an error, and what loads renders with every integrator, never panicking and never
//! planning beyond the memory budget.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let shaders = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    if let Err(e) = shadecut::testkit::scene_fuzz::scene_file(data, &shaders) {
        panic!("{e}");
    }
});
