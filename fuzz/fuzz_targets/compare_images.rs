//! Fuzz target: PNG/EXR decoding and the golden comparison of the decoded image.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = yanimoji::fuzz_api::compare_images(data);
});
