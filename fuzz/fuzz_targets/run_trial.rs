//! cargo-fuzz target `run_trial`: a text that checks without errors compiles, and one short trial
//! of each automaton runs without panicking.
//! The property lives in `fsac_fuzz` (src/lib.rs), shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The CLI reads files as UTF-8 and rejects anything else before fsac sees it.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match fsac_fuzz::check_spans(text) {
        Ok(checked) => {
            fsac_fuzz::run_trials(&checked);
        }
        Err(e) => panic!("{e}"),
    }
});
