#![doc = include_str!("../README.md")]

pub mod activation;
pub mod bench;
pub mod bop;
pub mod cli;
pub mod improv;
pub mod learning;
pub mod matching;
pub mod model;
pub mod rdf_io;
pub mod report;
pub mod session;
pub mod sim;
pub mod store;
pub mod transcript;
pub mod vocab;
pub mod world;
