//! aftc's integration tests live in `tests/tests/`; this library holds the controller the
//! macro generates from the paper's spec, and the helpers they share.

aftc_macros::controller!("../aftc-core/specs/li2023.toml");

/// `cases` proptest cases (or `AFTC_FUZZ_CASES` of them, for a longer local run), no
/// failure persistence (the failing input is printed).
#[must_use]
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    let cases = std::env::var("AFTC_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(cases);
    proptest::test_runner::Config {
        cases,
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    }
}
