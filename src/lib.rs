#![doc = include_str!("../README.md")]

pub mod algo;
pub mod bop;
pub mod engine;
#[cfg(feature = "explain")]
pub mod explain;
pub mod kernels;
pub mod model;
pub mod rdf_io;
#[cfg(feature = "serve")]
pub mod serve;
pub mod session;
pub mod store;
pub mod vocab;
#[cfg(feature = "workload")]
pub mod workload;
