#![doc = include_str!("../README.md")]

pub mod cli;
pub mod model;
pub mod store;
pub mod vocab;
pub mod activation;
pub mod bop;
pub mod improv;
pub mod learning;
pub mod matching;
pub mod session;
pub mod transcript;
pub mod compare;
