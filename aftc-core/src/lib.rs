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
//! The paper's spec, lowered to its program and simulated for two seconds on the
//! interpreter (the `aftc` binary runs the same loop on code generated from the spec):
//!
//! ```
//! use aftc_core::program::{Interp, Program};
//! use aftc_core::sim::{Settings, simulate};
//! use aftc_core::spec::Spec;
//!
//! let spec = Spec::default_spec()?;
//! let model = Interp::new(Program::new(&spec)?);
//! let params = spec.param_table(None, &[])?.values;
//! let settings = Settings { t_end: 2.0, ..Settings::from_spec(&spec) };
//! let run = simulate(&spec, &model, &params, &settings, &mut |_t| {})?;
//! assert!(run.stop.is_none());
//! assert!(run.summary.margins.iter().all(|m| m.kept));
//! # Ok::<(), Box<dyn std::error::Error>>(())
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
