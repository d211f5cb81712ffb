//! The weights of the wASN: the rules every write keeps (`rules.rs`),
//! their check while a load streams (`ledger.rs`), and eq. (12) applied by
//! the store from the weight it holds (`learn.rs`).
//!
//! Architecture invariant: every write path (loads, user updates, map
//! imports, learning) goes through the rules here; none writes a weight
//! they refuse.

pub(super) mod learn;
pub(super) mod ledger;
pub(super) mod rules;
