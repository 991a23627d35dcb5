//! Empty: a build script makes cargo build the `[build-dependencies]` whose host features this
//! crate unifies (see its `Cargo.toml`).
fn main() {}
