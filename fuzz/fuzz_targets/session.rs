//! Fuzz target: see `wasn_fuzz::session`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| wasn_fuzz::session(data));
