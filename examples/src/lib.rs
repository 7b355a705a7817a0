//! Runnable examples of the copaint crates; see `examples/examples/*.rs` and run them with
//! `cargo run --example NAME` from the workspace root.
//!
//! [`shared_demo_path`] locates the taught c-shaped demonstration that sits beside the project
//! (`cli/data/c_shape_demo.csv`, the workspace's one copy); every example also takes a path on its command line.

use std::path::PathBuf;

/// Path of the shared c-shaped demonstration, `cli/data/c_shape_demo.csv` in the
/// workspace, or the first command-line argument when one is given.
pub fn shared_demo_path() -> PathBuf {
    if let Some(arg) = std::env::args().nth(1) {
        return PathBuf::from(arg);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cli/data/c_shape_demo.csv")
}
