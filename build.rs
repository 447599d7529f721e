//! Rebuilds the crate when the bundled data changes: `include_dir!` (src/bundled.rs)
//! cannot tell cargo which files it read.

fn main() {
    println!("cargo::rerun-if-changed=sessions");
    println!("cargo::rerun-if-changed=models");
}
