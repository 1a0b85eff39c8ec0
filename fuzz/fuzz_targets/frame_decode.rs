//! Fuzz target `frame_decode`: see `sled_fuzz::frame_decode`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| sled_fuzz::frame_decode(data));
