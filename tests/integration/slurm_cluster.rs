//! A real one-node Slurm cluster (`tests/slurm/run.sh`): a 4-trial search and a tiny
//! `eval paper`, each submitted as a job array with a dependent final job, give the local
//! runs' results. Skipped, saying why, without root or without Slurm and munge installed,
//! unless `EMPATHIC_REQUIRE_SLURM` is set (`.ci/run` sets it after installing them).

use std::path::Path;
use std::process::Command;

#[test]
fn a_search_on_a_one_node_cluster_equals_the_local_run() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/run.sh");
    let output = Command::new("bash")
        .arg(&script)
        .env("EMPATHIC_BIN", env!("CARGO_BIN_EXE_empathic"))
        .output()
        .expect("bash runs the Slurm script");
    let said = String::from_utf8_lossy(&output.stdout);
    let errors = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{said}\n{errors}");
    if said.contains("SKIPPED") {
        assert!(std::env::var_os("EMPATHIC_REQUIRE_SLURM").is_none(), "Slurm is required: {said}");
        eprintln!("{said}");
        return;
    }
    assert!(said.contains("PASSED"), "{said}\n{errors}");
}
