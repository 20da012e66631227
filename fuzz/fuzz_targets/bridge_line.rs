//! cargo-fuzz target `bridge_line`: see `fuzz/src/bridge_line.rs` for what it asserts.
//! The property lives in `fsac_fuzz`, shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // Any bytes: the robot's output is not checked before fsac reads it.
    if let Err(e) = fsac_fuzz::bridge_line::fuzz_bridge_line(data) {
        panic!("{e}");
    }
});
