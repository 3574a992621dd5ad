//! # aftc-core
//!
//! The language and the math of aftc: a spec file states an adaptive controller, its
//! plant and its scenario the way a paper does; this crate parses it ([`spec`]), holds its
//! formulas as symbolic expressions ([`expr`]), differentiates them ([`diff`]), lowers
//! them into straight-line programs ([`program`]), prints them as Rust ([`codegen`]) and
//! simulates the closed loop ([`sim`]).
//!
//! Only [`rt`], the runtime math that generated code calls, is available without the
//! `std` feature, so generated controllers build in `#![no_std]` crates.
//!
//! ```

//! ```
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "std")]
pub mod codegen;
#[cfg(feature = "std")]
pub mod program;
pub mod rt;
#[cfg(feature = "std")]
pub mod sim;
#[cfg(feature = "std")]
pub mod spec;

#[cfg(feature = "std")]
pub mod diff;
#[cfg(feature = "std")]
pub mod expr;
