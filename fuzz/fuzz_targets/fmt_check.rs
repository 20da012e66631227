//! cargo-fuzz target `fmt_check`: formatting a text that parses does not change the checker's
//! codes and messages.
//! The property lives in `fsac_fuzz` (src/lib.rs), shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The CLI reads files as UTF-8 and rejects anything else before fsac sees it.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let checked = match fsac_fuzz::check_spans(text) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    };
    if let Err(e) = fsac_fuzz::fmt_check(text, &checked) {
        panic!("{e}");
    }
});
