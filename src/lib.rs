//! Umbrella crate of the melarm workspace.
//!
//! It re-exports [`melarm_core`] so that the README's Rust examples run as
//! doctests of this crate and the criterion benchmarks in `benches/` can
//! live at the repository root. The core's integration tests live with the
//! core, in `crates/melarm-core/tests/`.
#![forbid(unsafe_code)]

// The README's Rust examples run as doctests of this crate.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

pub use melarm_core::*;
