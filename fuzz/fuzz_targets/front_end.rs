//! Arbitrary bytes as shader source: never panic, hang or overflow; what compiles also JITs.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = shadecut::testkit::fuzzing::front_end(data) {
        panic!("{e}");
    }
});
