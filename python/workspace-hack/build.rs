//! Empty: its only purpose is that cargo resolves this crate's
//! `[build-dependencies]` (see src/lib.rs).
fn main() {}
