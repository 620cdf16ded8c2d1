//! Fuzz target: the weights readers (`--weights` text, `--weights-file` JSON) and `--sequence`
//! lines on the same bytes.
#![no_main]

use yanimoji::fuzz_api;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = fuzz_api::weights_text(data);
    let _ = fuzz_api::weights_json(data);
    let _ = fuzz_api::sequence_lines(data);
});
