//! # aftc-macros
//!
//! Thin procedural macros over `aftc_core`: they read a spec file, call the library's
//! code generator, and turn the library's located errors into compile errors.
//!
//! - `controller!("specs/my.toml")` expands into a module named after the spec's
//!   `meta.name` with the generated controller, plant and parameters (see
//!   `aftc_core::codegen`). The path is relative to the calling crate's
//!   `CARGO_MANIFEST_DIR`; the expansion includes the file with `include_bytes!`, so
//!   editing the spec rebuilds the crate.
//!
//! - `certify!("specs/my.toml")` expands into one `#[test]` per `[[claims]]` entry of the
//!   spec. Each calls `aftc_verify::verify::check_claim`: a claim marked
//!   `expect = "holds"` fails its test unless it is certified (or sampled where the claim
//!   says that is enough); `expect = "fails"` needs a counterexample; a claim without an
//!   expectation fails its test. The failure message is the report line with the
//!   counterexample. The expansion calls `::aftc_verify::verify::check_claim`, a crate a
//!   procedural macro cannot bring along: the calling crate depends on `aftc-verify` itself
//!   (as a dev-dependency, for tests).
//!   It adds one `#[test]` per `[[theorems]]` entry too (`theorem_<name>`), which calls
//!   `aftc_verify::theorem::check_theorem`: the theorem's whole chain checked, failing
//!   unless the verdict meets its `expect`.
//!
//! ```text
//! aftc_macros::controller!("specs/li2023.toml");
//! let p = li2023::PARAMS[0];
//! assert_eq!(li2023::barrier(0.0, p.s_hi_l, p.s_lo_l), 0.0);
//! ```

use proc_macro::TokenStream;
use proc_macro2::Span;
use std::path::PathBuf;
use syn::LitStr;

/// The spec file a macro names, resolved against the calling crate's manifest directory.
fn spec_path(lit: &LitStr) -> PathBuf {
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    PathBuf::from(dir).join(lit.value())
}

/// Loads the spec a macro names; a failure is a compile error at the literal.
fn load(lit: &LitStr) -> Result<(aftc_core::spec::Spec, PathBuf), syn::Error> {
    let path = spec_path(lit);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        syn::Error::new(
            lit.span(),
            format!("cannot read spec file `{}`: {e}", path.display()),
        )
    })?;
    let spec = aftc_core::spec::Spec::parse(&text, &lit.value())
        .map_err(|e| syn::Error::new(lit.span(), format!("error in spec {e}")))?;
    Ok((spec, path))
}

fn expand_controller(lit: &LitStr) -> Result<proc_macro2::TokenStream, syn::Error> {
    let (spec, path) = load(lit)?;
    let module = aftc_core::codegen::generate(&spec).map_err(|e| {
        let msg = match &e {
            aftc_core::codegen::CodegenError::Program(p) => {
                format!("error in spec {}", spec.error_at(&p.output, p.to_string()))
            }
            other => other.to_string(),
        };
        syn::Error::new(lit.span(), msg)
    })?;
    let abs = LitStr::new(&path.display().to_string(), Span::call_site());
    Ok(quote::quote! {
        const _: &[u8] = include_bytes!(#abs);
        #module
    })
}

/// Expands a spec file into a module of generated Rust (see the crate docs).
#[proc_macro]
pub fn controller(input: TokenStream) -> TokenStream {
    let lit = syn::parse_macro_input!(input as LitStr);
    expand_controller(&lit)
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

/// A test name for claim `k` with equation number `eq`: `claim_44`, `claim_tanh_fact`, …
/// (`prefix` is `claim` or `theorem`).
fn test_name(prefix: &str, eq: &str, k: usize, taken: &mut Vec<String>) -> proc_macro2::Ident {
    let mut base: String = eq
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    while base.contains("__") {
        base = base.replace("__", "_");
    }
    base = base.trim_matches('_').to_string();
    let mut name = format!("{prefix}_{base}");
    if taken.contains(&name) {
        name = format!("{name}_{k}");
    }
    taken.push(name.clone());
    proc_macro2::Ident::new(&name, Span::call_site())
}

fn expand_certify(lit: &LitStr) -> Result<proc_macro2::TokenStream, syn::Error> {
    let (spec, path) = load(lit)?;
    let abs = LitStr::new(&path.display().to_string(), Span::call_site());
    let file = LitStr::new(&lit.value(), Span::call_site());
    let mut taken = Vec::new();
    let tests = spec.claims.iter().enumerate().map(|(k, c)| {
        let eq = c.eq.as_deref().unwrap_or("");
        let name = test_name("claim", eq, k, &mut taken);
        let doc = format!(" ({eq}) {}: `{}`", c.name, c.text);
        quote::quote! {
            #[doc = #doc]
            #[test]
            fn #name() {
                match ::aftc_verify::verify::check_claim(include_str!(#abs), #file, #k) {
                    Ok(report) => eprintln!("{report}"),
                    Err(message) => panic!("{message}"),
                }
            }
        }
    });
    let tests: Vec<proc_macro2::TokenStream> = tests.collect();
    let theorems = spec.theorems.iter().enumerate().map(|(k, t)| {
        let name = test_name("theorem", &t.name, k, &mut taken);
        let doc = format!(" {}: `{}`, its whole proof checked", t.name, t.base.text);
        quote::quote! {
            #[doc = #doc]
            #[test]
            fn #name() {
                match ::aftc_verify::theorem::check_theorem(include_str!(#abs), #file, #k) {
                    Ok(report) => eprintln!("{report}"),
                    Err(message) => panic!("{message}"),
                }
            }
        }
    });
    Ok(quote::quote! { #(#tests)* #(#theorems)* })
}

/// Expands into one `#[test]` per claim of a spec file (see the crate docs).
#[proc_macro]
pub fn certify(input: TokenStream) -> TokenStream {
    let lit = syn::parse_macro_input!(input as LitStr);
    expand_certify(&lit)
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}
