//! Fuzz target: every landmark reader (`.pts`, face_recognition JSON, a landmark file, synth/detect
//! JSON Lines, OpenFace CSV) on the same bytes.
#![no_main]

use yanimoji::fuzz_api;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = fuzz_api::pts(data);
    let _ = fuzz_api::landmarks_json(data);
    let _ = fuzz_api::landmark_file(data);
    let _ = fuzz_api::landmark_jsonl(data);
    let _ = fuzz_api::openface_csv(data);
});
