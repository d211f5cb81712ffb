#![doc = include_str!("../README.md")]

pub mod algo;
pub mod bench;
pub mod bop;
pub mod cli;
pub mod compare;
pub mod engine;
pub mod import_map;
pub mod interop;
pub mod model;
pub mod report;
pub mod session;
pub mod sim;
pub mod store;
pub mod transcript;
pub mod vocab;
pub mod world;
