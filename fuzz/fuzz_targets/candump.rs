//! Fuzz target `candump`: see `sled_fuzz::candump`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| sled_fuzz::candump(data));
