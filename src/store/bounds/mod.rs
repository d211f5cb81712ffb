//! The bounds on what a user's input and a query's time may cost, each
//! checked before the work it bounds: the nesting of Turtle and SPARQL
//! text (`depth.rs`), the depth of a parsed plan (`plan.rs`), deadlines
//! (`limit.rs`) and their hard stop inside an evaluation (`guard.rs`).
//!
//! Architecture invariant: no input reaches a recursive parser, serializer
//! or evaluator of oxigraph unbounded, so no input can overflow a stack.

pub mod depth;
pub(super) mod guard;
pub(super) mod limit;
pub(super) mod plan;
