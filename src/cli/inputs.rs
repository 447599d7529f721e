//! The files several commands read: an OpenFace CSV, a robot trajectory with its
//! table.

use std::path::Path;

use anyhow::{Result, bail};

use crate::session::format::TABLE_FILE;
use crate::sorting::table::Table;
use crate::sorting::trajectory::Trajectory;

/// Reads the rows of one face of an OpenFace CSV for a command, warning about a torn last
/// line and the rows of other faces left out; a Robotaxi `.record` given instead is
/// named for what it is.
pub(super) fn read_openface(
    file: &Path,
    face: u32,
) -> Result<crate::reactions::openface::Recording> {
    if file.extension().is_some_and(|ext| ext == "record") {
        anyhow::bail!(
            "{} is a Robotaxi episode (.record), not an OpenFace CSV: this command reads \
             OpenFace FeatureExtraction output (frame, timestamp, AU and pose columns)",
            file.display()
        );
    }
    let recording = crate::reactions::openface::read_csv(file, face)?;
    if let Some(torn) = &recording.torn_final_line {
        eprintln!("warning: {torn}");
    }
    if let Some(note) = recording.other_faces_note(&file.display().to_string()) {
        eprintln!("note: {note}");
    }
    Ok(recording)
}

/// Reads a trajectory and its table, and checks one against the other.
pub(super) fn load_checked(file: &Path, table: Option<&Path>) -> Result<(Trajectory, Table)> {
    if file.extension().is_some_and(|ext| ext == "record") {
        bail!(
            "{} is a Robotaxi episode (.record), not a robot trajectory: the sorting commands \
             read trajectory CSVs (time_s, q1..q7, gripper_m, attached, segment, ...), like \
             those in sessions/sorting/",
            file.display()
        );
    }
    let table_path = match table {
        Some(path) => path.to_owned(),
        None => file.with_file_name(TABLE_FILE),
    };
    if table.is_none() && !table_path.exists() {
        bail!("{}: no {TABLE_FILE} beside it; name the table with --table FILE", file.display());
    }
    Ok(crate::sorting::load_checked(file, &table_path)?)
}
