// The path is relative to the manifest directory of the crate that trybuild generates,
// `target/tests/trybuild/aftc-tests/`: four levels below the workspace root.
aftc_macros::controller!("../../../../tests/ui/specs/unknown_name.toml");

fn main() {}
