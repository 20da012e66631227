//! cargo-fuzz target `bridge_exchange`: see `fuzz/src/bridge_exchange.rs` for what it asserts.
//! The property lives in `fsac_fuzz`, shared with the loop.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // Any bytes: the robot's output is not checked before fsac reads it.
    if let Err(e) = fsac_fuzz::bridge_exchange::fuzz_bridge_exchange(data) {
        panic!("{e}");
    }
});
