//! Fuzz target `config`: see `sled_fuzz::config`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| sled_fuzz::config(data));
