//! cargo-fuzz target `lsp_edits`: see `fsac_fuzz::lsp_edits` (src/lsp_edits.rs) for the property.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = fsac_fuzz::lsp_edits::fuzz_lsp_edits(data) {
        panic!("{e}");
    }
});
