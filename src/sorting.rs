//! The robotic sorting task (the paper's deployment domain, SORTING.md): a Franka Panda
//! puts objects into a recycling bin, +2 for a can, -1 for anything else.
//!
//! - [`arm`]: forward kinematics from the Panda's DH parameters, inverse kinematics.
//! - [`table`]: the bin and the objects on the table (`table.json`).
//! - [`trajectory`]: the 40 Hz trajectory file, its checks, its events and the
//!   observer's timeline.
//! - [`builtin`]: the eight trajectories made from key-frames.

pub mod arm;
pub mod builtin;
pub mod table;
pub mod trajectory;

pub use table::Table;
pub use trajectory::Trajectory;

use std::path::Path;

use table::TableError;
use trajectory::TrajectoryError;

/// A trajectory or its table that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error(transparent)]
    Table(#[from] TableError),
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
}

/// Reads a trajectory and its table and checks one against the other.
pub fn load_checked(file: &Path, table: &Path) -> Result<(Trajectory, Table), LoadError> {
    let table = Table::read(table)?;
    let trajectory = Trajectory::read(file)?;
    trajectory.check(&table).map_err(|(line, message)| match line {
        0 => TrajectoryError::File { path: file.to_owned(), message },
        line => TrajectoryError::Line { path: file.to_owned(), line, message },
    })?;
    Ok((trajectory, table))
}
