//! The pure algorithms of the paper, on dense ids: activation on a CSR
//! (eq. 9 and its output rule), SIM (eq. 7), the weight update (eq. 12) and
//! the most reliable chain of the initial deliberation.
//!
//! Architecture invariant: no RDF and no IO; nothing here can fail once its
//! parameters are validated.

pub mod activation;
pub mod activation_packed;
pub mod activation_sliced;
pub mod kernel;
pub mod learning;
pub mod matching;
pub mod path;
