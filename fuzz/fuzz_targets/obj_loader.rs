//! Arbitrary bytes into the OBJ parser: it must return a scene or an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = accel_core::obj::parse_obj(data, std::path::Path::new("fuzz.obj"));
});
