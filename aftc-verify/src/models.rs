//! The models the CLI can run: the controller that `controller!` generated from the
//! embedded paper spec, and the interpreter for any other spec.

use aftc_core::program::{Interp, Program, ProgramError};
use aftc_core::rt::Model;
use aftc_core::spec::Spec;

aftc_macros::controller!("../aftc-core/specs/li2023.toml");

/// Which implementation runs a spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Engine {
    /// Code generated at compile time from the same spec (fingerprints match).
    Generated,
    /// The interpreter of the spec's program (any spec file).
    Interpreted,
}

/// A model for `spec`: the generated code when it was compiled from this very spec, the
/// interpreter otherwise.
///
/// # Errors
/// When the spec does not lower into a program.
pub fn model_for(spec: &Spec) -> Result<(Box<dyn Model + Sync>, Engine), ProgramError> {
    Ok(model_of(&Program::new(spec)?))
}

/// The model of a spec's program `prog`: the generated code when it was compiled from this
/// very program, the interpreter otherwise.
#[must_use]
pub fn model_of(prog: &Program) -> (Box<dyn Model + Sync>, Engine) {
    if prog.fingerprint() == li2023::FINGERPRINT {
        return (Box::new(li2023::Model), Engine::Generated);
    }
    (Box::new(Interp::new(prog.clone())), Engine::Interpreted)
}
