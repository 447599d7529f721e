//! The data bundled with the binary: the simulated sessions (`sessions/`) and the
//! bundled training run (`models/bundled-cohort/`), built in so that a binary copied to
//! a lab machine, or installed with `cargo install`, works from any folder.
//!
//! The views and commands read sessions from folders, so the bundled files are written
//! out once into a folder of their own under the user's cache (`$XDG_CACHE_HOME`, else
//! `~/.cache`, else the temporary folder), named by the files' digest: a new build with
//! other data writes a new folder, and nothing of the clone it was built in is read.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use include_dir::{Dir, DirEntry, include_dir};
use sha2::{Digest, Sha256};

static SESSIONS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/sessions");
static MODELS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/models");

/// The bundled folders, by their name in the repository.
const FOLDERS: [(&str, &Dir<'static>); 2] = [("sessions", &SESSIONS), ("models", &MODELS)];

/// The bundled data could not be written out.
#[derive(Debug, thiserror::Error)]
#[error("writing the bundled data into {}: {source}", .path.display())]
pub struct BundledError {
    pub path: PathBuf,
    #[source]
    pub source: io::Error,
}

/// The folder holding the bundled data (`sessions/`, `models/`), written on first use.
pub fn root() -> Result<PathBuf, BundledError> {
    // Held while unpacking, so that the threads of one process write one copy.
    static ROOT: Mutex<Option<PathBuf>> = Mutex::new(None);
    let mut root = ROOT.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(root) = root.as_ref() {
        return Ok(root.clone());
    }
    let unpacked = unpacked(&cache_folder())?;
    *root = Some(unpacked.clone());
    Ok(unpacked)
}

/// A bundled file or folder by its path in the repository (`sessions/sim-00-...`).
pub fn path(relative: &str) -> Result<PathBuf, BundledError> {
    Ok(root()?.join(relative))
}

fn cache_folder() -> PathBuf {
    let home_cache = || std::env::var_os("HOME").map(|home| Path::new(&home).join(".cache"));
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .filter(|path| path.is_absolute())
        .or_else(home_cache)
        .unwrap_or_else(std::env::temp_dir)
        .join("empathic")
}

/// The digest of every bundled file's path and contents, naming the unpacked folder.
fn digest() -> String {
    let mut hasher = Sha256::new();
    for (name, dir) in FOLDERS {
        for file in files(dir) {
            hasher.update(name.as_bytes());
            hasher.update(file.path().to_string_lossy().as_bytes());
            hasher.update((file.contents().len() as u64).to_le_bytes());
            hasher.update(file.contents());
        }
    }
    let digest = hasher.finalize();
    digest.iter().take(8).fold(String::new(), |mut hex, byte| {
        let _ = write!(hex, "{byte:02x}");
        hex
    })
}

/// The bundled data unpacked under `cache`, written there unless a complete copy is:
/// a copy is written beside its final name and renamed into place, so a reader never
/// sees a half-written one.
fn unpacked(cache: &Path) -> Result<PathBuf, BundledError> {
    let root = cache.join(format!("bundled-{}-{}", env!("CARGO_PKG_VERSION"), digest()));
    if root.is_dir() {
        return Ok(root);
    }
    let at = |path: &Path| {
        let path = path.to_owned();
        move |source| BundledError { path, source }
    };
    std::fs::create_dir_all(cache).map_err(at(cache))?;
    let staging = cache.join(format!(".bundled-{}", std::process::id()));
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(at(&staging))?;
    }
    for (name, dir) in FOLDERS {
        for file in files(dir) {
            let target = staging.join(name).join(file.path());
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(at(parent))?;
            }
            std::fs::write(&target, file.contents()).map_err(at(&target))?;
        }
    }
    match std::fs::rename(&staging, &root) {
        Ok(()) => Ok(root),
        // Another process put its complete copy there first.
        Err(_) if root.is_dir() => {
            std::fs::remove_dir_all(&staging).map_err(at(&staging))?;
            Ok(root)
        }
        Err(source) => Err(BundledError { path: root, source }),
    }
}

/// Every file below `dir`, depth first in the order they were bundled.
fn files(dir: &'static Dir<'static>) -> Vec<&'static include_dir::File<'static>> {
    let mut found = Vec::new();
    for entry in dir.entries() {
        match entry {
            DirEntry::Dir(inner) => found.extend(files(inner)),
            DirEntry::File(file) => found.push(file),
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bundled_data_unpacks_once_with_every_file_as_in_the_repository() {
        let cache = tempfile::tempdir().unwrap();
        let root = unpacked(cache.path()).unwrap();
        let repository = Path::new(env!("CARGO_MANIFEST_DIR"));
        let session = "sessions/sim-00-mixed-seed2020/openface.csv";
        assert_eq!(
            std::fs::read(root.join(session)).unwrap(),
            std::fs::read(repository.join(session)).unwrap()
        );
        let model = "models/bundled-cohort/run.json";
        assert_eq!(
            std::fs::read(root.join(model)).unwrap(),
            std::fs::read(repository.join(model)).unwrap()
        );
        let written = std::fs::metadata(root.join(session)).unwrap().modified().unwrap();
        assert_eq!(unpacked(cache.path()).unwrap(), root, "a complete copy is used again");
        let again = std::fs::metadata(root.join(session)).unwrap().modified().unwrap();
        assert_eq!(written, again, "and not written again");
        let entries: Vec<_> = std::fs::read_dir(cache.path()).unwrap().collect();
        assert_eq!(entries.len(), 1, "no staging folder is left behind");
    }

    #[test]
    fn an_unwritable_cache_is_an_error_naming_the_folder() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("not-a-folder");
        std::fs::write(&file, "").unwrap();
        let error = unpacked(&file.join("empathic")).unwrap_err();
        assert!(error.to_string().contains("not-a-folder"), "{error}");
    }
}
