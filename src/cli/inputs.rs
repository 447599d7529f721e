//! The files several commands read: an OpenFace CSV, a robot trajectory with its
//! table.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use anyhow::{Result, bail};

use super::console::LeftOut;
use crate::reactions::openface::FrameReader;
use crate::session::format::TABLE_FILE;
use crate::sorting::table::Table;
use crate::sorting::trajectory::Trajectory;

/// Opens an OpenFace CSV for a command, reading its header; a Robotaxi `.record` given
/// instead is named for what it is. Its rows are read as the command takes them;
/// [`warn_openface`] then says what reading left out.
pub(super) fn open_openface(file: &Path, face: u32) -> Result<FrameReader<BufReader<File>>> {
    if file.extension().is_some_and(|ext| ext == "record") {
        anyhow::bail!(
            "{} is a Robotaxi episode (.record), not an OpenFace CSV: this command reads \
             OpenFace FeatureExtraction output (frame, timestamp, AU and pose columns)",
            file.display()
        );
    }
    Ok(FrameReader::open(file, face)?)
}

/// Warns about a torn last line and notes the rows of other faces left out, once the
/// command has read an OpenFace CSV to its end.
pub(super) fn warn_openface<R>(frames: &FrameReader<R>) {
    openface_left_out(frames).say();
}

/// What [`warn_openface`] says, held back to go under an error about the same file.
pub(super) fn openface_left_out<R>(frames: &FrameReader<R>) -> LeftOut {
    let torn = frames.torn_final_line().map(|torn| format!("warning: {torn}"));
    let faces = frames.other_faces_note().map(|note| format!("note: {note}"));
    LeftOut::new(torn.into_iter().chain(faces).collect())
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
