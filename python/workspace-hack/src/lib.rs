//! Nothing to call: this crate only pins features.
//!
//! `pip install ./python` builds the extension with maturin, which runs
//! cargo on the `rmuq-python` package alone. Cargo resolves a dependency's
//! features over the packages it builds, so alone that package would get
//! narrower features of tokio, serde, rand and others than the whole
//! workspace's build gives them, and every crate above them (the core
//! included) would compile a second time, for minutes, in the same target
//! directory. Depending on this crate, the extension's own build asks for
//! exactly the workspace's features and reuses what `cargo test --workspace`
//! has already compiled: the usual "workspace hack", kept by a test
//! instead of a tool.
