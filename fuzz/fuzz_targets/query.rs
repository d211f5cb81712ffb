//! Fuzz target: see `wasn_fuzz::query`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| wasn_fuzz::query(data));
