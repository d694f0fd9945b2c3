//! Each runtime intrinsic (through its C ABI wrapper) vs an independent oracle.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = shadecut::testkit::fuzzing::intrinsics(data) {
        panic!("{e}");
    }
});
