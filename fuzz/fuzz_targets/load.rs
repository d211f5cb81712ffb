//! Fuzz target: see `wasn_fuzz::load`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| wasn_fuzz::load(data));
