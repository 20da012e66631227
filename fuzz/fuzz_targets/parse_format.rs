//! cargo-fuzz target `parse_format`: parse; if the text parses, format it: the result parses to the same
//! tree and comments, and formatting it again changes nothing.
//! The property lives in `fsac_fuzz` (src/lib.rs), shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The CLI reads files as UTF-8 and rejects anything else before fsac sees it.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = fsac_fuzz::parse_format(text) {
        panic!("{e}");
    }
});
