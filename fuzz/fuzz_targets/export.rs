//! cargo-fuzz target `export`: every automaton of a checked text exported to
//! every robot runtime: XML well-formed, SMACH literals valid and meant.
//! The property lives in `fsac_fuzz::export`, shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = fsac_fuzz::export::fuzz_export(data) {
        panic!("{e}");
    }
});
