//! Fuzz target: the golden manifest reader and case validation.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = yanimoji::fuzz_api::golden_manifest(data);
});
