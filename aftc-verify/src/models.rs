//! The models the CLI can run: the controllers that `controller!` generated from every spec
//! file of the repository (`aftc-core/specs/*.toml`), and the interpreter for any other spec.

use aftc_core::program::{Interp, Program, ProgramError};
use aftc_core::rt::Model;
use aftc_core::spec::Spec;

aftc_macros::controller!("../aftc-core/specs/li2023.toml");
aftc_macros::controller!("../aftc-core/specs/kanayama1990.toml");
aftc_macros::controller!("../aftc-core/specs/tee2009.toml");
aftc_macros::controller!("../aftc-core/specs/desai2001.toml");
aftc_macros::controller!("../aftc-core/specs/bechlioulis2008.toml");
aftc_macros::controller!("../aftc-core/specs/bechlioulis2014.toml");
aftc_macros::controller!("../aftc-core/specs/ilchmann2002.toml");
aftc_macros::controller!("../aftc-core/specs/jin2013.toml");
aftc_macros::controller!("../aftc-core/specs/krstic1992.toml");
aftc_macros::controller!("../aftc-core/specs/swaroop2000.toml");
aftc_macros::controller!("../aftc-core/specs/tee2011.toml");
aftc_macros::controller!("../aftc-core/specs/tee2012.toml");

/// A boxed generated model.
type Make = fn() -> Box<dyn Model + Sync>;

/// The generated models, each with its spec's name and program fingerprint.
const GENERATED: &[(&str, u64, Make)] = &[
    ("li2023", li2023::FINGERPRINT, || Box::new(li2023::Model)),
    ("kanayama1990", kanayama1990::FINGERPRINT, || {
        Box::new(kanayama1990::Model)
    }),
    ("tee2009", tee2009::FINGERPRINT, || Box::new(tee2009::Model)),
    ("desai2001", desai2001::FINGERPRINT, || {
        Box::new(desai2001::Model)
    }),
    ("bechlioulis2008", bechlioulis2008::FINGERPRINT, || {
        Box::new(bechlioulis2008::Model)
    }),
    ("bechlioulis2014", bechlioulis2014::FINGERPRINT, || {
        Box::new(bechlioulis2014::Model)
    }),
    ("ilchmann2002", ilchmann2002::FINGERPRINT, || {
        Box::new(ilchmann2002::Model)
    }),
    ("jin2013", jin2013::FINGERPRINT, || Box::new(jin2013::Model)),
    ("krstic1992", krstic1992::FINGERPRINT, || {
        Box::new(krstic1992::Model)
    }),
    ("swaroop2000", swaroop2000::FINGERPRINT, || {
        Box::new(swaroop2000::Model)
    }),
    ("tee2011", tee2011::FINGERPRINT, || Box::new(tee2011::Model)),
    ("tee2012", tee2012::FINGERPRINT, || Box::new(tee2012::Model)),
];

/// The names of the specs whose generated code is compiled into this crate.
#[must_use]
pub fn generated_specs() -> Vec<&'static str> {
    GENERATED.iter().map(|g| g.0).collect()
}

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
    let fingerprint = prog.fingerprint();
    match GENERATED.iter().find(|g| g.1 == fingerprint) {
        Some(&(_, _, make)) => (make(), Engine::Generated),
        None => (Box::new(Interp::new(prog.clone())), Engine::Interpreted),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every spec file of `aftc-core/specs` has its generated code compiled in (so that the
    /// real compiler builds what `aftc derive` prints for it), and runs on it.
    #[test]
    fn every_spec_of_the_repository_runs_on_its_generated_code() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../aftc-core/specs");
        let mut names = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let spec = Spec::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            let (_, engine) = model_for(&spec).unwrap();
            assert_eq!(engine, Engine::Generated, "{}", path.display());
            names.push(spec.name);
        }
        names.sort();
        let mut compiled = generated_specs();
        compiled.sort_unstable();
        assert_eq!(names, compiled);
    }
}
