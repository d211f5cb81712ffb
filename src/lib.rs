#![doc = include_str!("../README.md")]

pub mod algo;
pub mod bop;
pub mod compare;
pub mod engine;
pub mod import_map;
pub mod interop;
pub mod model;
pub mod session;
pub mod store;
pub mod vocab;
#[cfg(feature = "workload")]
pub mod workload;
