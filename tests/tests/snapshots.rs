//! Snapshots (insta) of the generated Rust: the paper's barrier and its derivative, Δ, the
//! performance function Φ and Φ̇, and the whole generated module of every spec file in the
//! repository (`aftc-core/specs/*.toml`, `tests/specs/*.toml`; a new file gets a snapshot
//! of its own automatically). A change to code generation shows up here as a diff to
//! review.

use aftc_core::codegen::{function_source, generate_pretty};
use aftc_core::spec::Spec;
use std::path::{Path, PathBuf};

fn paper() -> Spec {
    Spec::default_spec().expect("the embedded paper spec loads")
}

#[test]
fn barrier_and_its_derivative() {
    insta::assert_snapshot!("barrier", function_source(&paper(), "barrier").unwrap());
}

#[test]
fn delta() {
    insta::assert_snapshot!("delta", function_source(&paper(), "delta").unwrap());
}

#[test]
fn performance_function_and_its_rate() {
    insta::assert_snapshot!("ppf", function_source(&paper(), "ppf").unwrap());
}

/// Every `*.toml` directly in `dir`, sorted.
fn spec_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_spec_file_generates_the_same_module() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dirs = [root.join("../aftc-core/specs"), root.join("specs")];
    let mut seen = Vec::new();
    for dir in &dirs {
        for path in spec_files(dir) {
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            assert!(
                !seen.contains(&stem),
                "two spec files are named {stem}.toml: their snapshots would collide"
            );
            let spec = Spec::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            let code = generate_pretty(&spec).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            insta::assert_snapshot!(format!("module_{stem}"), code);
            seen.push(stem);
        }
    }
    for must in ["li2023", "pendulum"] {
        assert!(
            seen.iter().any(|s| s == must),
            "no spec file {must}.toml found in {dirs:?}"
        );
    }
}
