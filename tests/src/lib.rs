//! aftc's integration tests live in `tests/tests/`; this library holds the controller the
//! macro generates from the paper's spec, shared by them.

aftc_macros::controller!("../aftc-core/specs/li2023.toml");
