//! Fuzz target: dlib's model reader (shape predictor and face detector) on small inputs.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = yanimoji::fuzz_api::dlib_model(data);
});
