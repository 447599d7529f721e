//! Handing a job array and its gathering job to Slurm: what `train --slurm` and
//! `eval paper --slurm` share.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use super::console::{say, warn};

/// Writes a job array and the job gathering its results; with `submit`, hands both to
/// sbatch and prints their ids (`<array> job ID`, `final job ID`), else says how to.
/// `array` names the tasks' work, `gather` the final job's, in what is said.
pub(super) fn hand_to_slurm(
    jobs: &crate::cluster::ArrayAndGather,
    submit: bool,
    (array, gather): (&str, &str),
    out: &Path,
) -> Result<ExitCode> {
    warn(&jobs.write()?);
    if !submit {
        warn(&format!("submit with: {}", jobs.submit_command()));
        return Ok(ExitCode::SUCCESS);
    }
    let ids = jobs.submit()?;
    say(&format!("{array} job {}", ids.array));
    say(&format!("final job {}", ids.gather));
    warn(&format!(
        "submitted: the {array} as job array {}, {gather} as job {} after it; results in {}",
        ids.array,
        ids.gather,
        out.display()
    ));
    Ok(ExitCode::SUCCESS)
}
