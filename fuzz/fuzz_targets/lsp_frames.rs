//! cargo-fuzz target `lsp_frames`: see `fsac_fuzz::lsp_frames` (src/lsp_frames.rs) for the property.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = fsac_fuzz::lsp_frames::fuzz_lsp_frames(data) {
        panic!("{e}");
    }
});
