//! cargo-fuzz target `check`: the checker on the text: every diagnostic label lies inside the
//! source it names, on char boundaries; rendering does not panic.
//! The property lives in `fsac_fuzz` (src/lib.rs), shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The CLI reads files as UTF-8 and rejects anything else before fsac sees it.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = fsac_fuzz::check_spans(text) {
        panic!("{e}");
    }
});
