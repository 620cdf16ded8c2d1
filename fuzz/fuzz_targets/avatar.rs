//! Fuzz target: the glTF/GLB loader on arbitrary bytes, morphing and anchors evaluated.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = yanimoji::fuzz_api::avatar(data);
});
