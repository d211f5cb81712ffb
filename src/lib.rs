#![doc = include_str!("../README.md")]

pub mod cli;
pub mod model;
pub mod store;
pub mod vocab;
