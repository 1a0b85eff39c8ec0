//! Fuzz target `record`: see `sled_fuzz::record`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| sled_fuzz::record(data));
