//! Fuzz target `filter_csv`: see `sled_fuzz::filter_csv`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| sled_fuzz::filter_csv(data));
