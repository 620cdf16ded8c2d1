//! Fuzz target: calibration and profile JSON (seed profile, seed calibration, solver calibration,
//! detector profile) on the same bytes.
#![no_main]

use yanimoji::fuzz_api;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = fuzz_api::seed_profile(data);
    let _ = fuzz_api::seed_calibration(data);
    let _ = fuzz_api::solver_calibration(data);
    let _ = fuzz_api::detector_profile(data);
});
