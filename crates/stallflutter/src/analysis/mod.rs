//! Analyses: each is a function of (model, settings) returning a typed result or error.

// Modules marked `allow(missing_docs)` are not documented item by item yet (their module
// docs are); the others are, and the crate's `missing_docs` lint keeps them so.
pub mod aft;
pub mod block_eigen;
#[allow(missing_docs)]
pub mod calibrate;
pub mod flutter;
pub mod harmonic_balance;
pub mod lco;
pub mod map;
pub mod modes;
pub mod reproduce;
pub mod speeds;
pub mod statics;
pub mod sweep;
pub mod time_march;
