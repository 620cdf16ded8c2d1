//! Fuzz target: the shape predictor and face detector on a fuzzed grey image and face box.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = yanimoji::fuzz_api::predictor(data);
});
