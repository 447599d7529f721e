//! The table as the observer sees it: the recycling bin, cans and other objects.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::arm::Vec3;

/// What an object is, for sorting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// An aluminium can: +2 in the bin.
    Can,
    /// Anything else: -1 in the bin.
    Other,
}

impl ObjectKind {
    /// The reward of putting this object in the bin.
    pub fn binned_reward(self) -> i32 {
        match self {
            Self::Can => 2,
            Self::Other => -1,
        }
    }
}

/// One object on the table, where it starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableObject {
    /// Short and unique: trajectories name objects by it.
    pub id: String,
    /// What the observer is told it is, e.g. "soda can".
    pub label: String,
    pub kind: ObjectKind,
    /// Its centre on the table (metres, base frame; the table top is z = 0).
    pub x: f64,
    pub y: f64,
    /// How tall it is; the gripper takes it at half height.
    pub height: f64,
}

impl TableObject {
    pub fn position(&self) -> Vec3 {
        [self.x, self.y, 0.0]
    }
}

/// The bin: an open box standing on the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bin {
    pub x: f64,
    pub y: f64,
    /// Side lengths along x and y, and height.
    pub depth: f64,
    pub width: f64,
    pub height: f64,
}

impl Bin {
    /// Whether a point's footprint is inside the bin's opening.
    pub fn covers(&self, point: Vec3) -> bool {
        (point[0] - self.x).abs() <= self.depth / 2.0
            && (point[1] - self.y).abs() <= self.width / 2.0
    }
}

/// The table layout file (`table.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    pub bin: Bin,
    pub objects: Vec<TableObject>,
}

/// A table file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

impl Table {
    /// The layout the built-in trajectories are made for: two cans, a plastic bottle
    /// and a paper cup in front of the robot, the bin to its right.
    pub fn standard() -> Self {
        let object = |id: &str, label: &str, kind, x, y, height| TableObject {
            id: id.to_owned(),
            label: label.to_owned(),
            kind,
            x,
            y,
            height,
        };
        Self {
            bin: Bin { x: 0.30, y: -0.45, depth: 0.22, width: 0.22, height: 0.25 },
            objects: vec![
                object("can-a", "soda can", ObjectKind::Can, 0.55, 0.18, 0.12),
                object("can-b", "beer can", ObjectKind::Can, 0.62, -0.12, 0.12),
                object("bottle", "plastic bottle", ObjectKind::Other, 0.48, 0.0, 0.20),
                object("cup", "paper cup", ObjectKind::Other, 0.66, 0.30, 0.10),
            ],
        }
    }

    pub fn object(&self, id: &str) -> Option<&TableObject> {
        self.objects.iter().find(|object| object.id == id)
    }

    /// Reads and checks a layout file.
    pub fn read(path: &Path) -> Result<Self, TableError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| TableError::Io { path: path.to_owned(), source })?;
        let invalid = |message: String| TableError::Invalid { path: path.to_owned(), message };
        let table: Self = serde_json::from_str(&text).map_err(|err| invalid(err.to_string()))?;
        table.check().map_err(invalid)?;
        Ok(table)
    }

    /// The layout as its file holds it.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    fn check(&self) -> Result<(), String> {
        for (i, object) in self.objects.iter().enumerate() {
            if self.objects[..i].iter().any(|other| other.id == object.id) {
                return Err(format!("objects[{i}]: id {:?} is used twice", object.id));
            }
            let numbers = [object.x, object.y, object.height];
            if numbers.iter().any(|v| !v.is_finite()) || object.height <= 0.0 {
                return Err(format!(
                    "objects[{i}] ({}): position and height must be finite, height > 0",
                    object.id
                ));
            }
            if self.bin.covers(object.position()) {
                return Err(format!("objects[{i}] ({}) starts inside the bin", object.id));
            }
        }
        let bin = [self.bin.x, self.bin.y, self.bin.depth, self.bin.width, self.bin.height];
        if bin.iter().any(|v| !v.is_finite()) || bin[2..].iter().any(|&v| v <= 0.0) {
            return Err("bin: position must be finite and its sizes positive".to_owned());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_standard_layout_round_trips_and_passes_its_checks() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("table.json");
        std::fs::write(&path, Table::standard().to_json()).unwrap();
        assert_eq!(Table::read(&path).unwrap(), Table::standard());
    }

    #[test]
    fn bad_layouts_name_the_file_and_the_object() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("table.json");
        let mut table = Table::standard();
        table.objects[1].id = "can-a".to_owned();
        std::fs::write(&path, table.to_json()).unwrap();
        let message = Table::read(&path).unwrap_err().to_string();
        assert!(
            message.contains("table.json: objects[1]: id \"can-a\" is used twice"),
            "{message}"
        );
        std::fs::write(&path, "{\"bin\": 3}").unwrap();
        assert!(Table::read(&path).unwrap_err().to_string().contains("table.json: invalid type"));
    }
}
