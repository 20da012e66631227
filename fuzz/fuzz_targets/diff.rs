//! cargo-fuzz target `diff`: two automata from the bytes (built over the explorer's skill
//! table, or two `.fsa` texts), diffed: no panic, an automaton and a renumbered copy of it
//! differ only by names, the shape search stays within its budget.
//! The property lives in `fsac_fuzz` (src/diff.rs), shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = fsac_fuzz::diff::fuzz_diff(data) {
        panic!("{e}");
    }
});
