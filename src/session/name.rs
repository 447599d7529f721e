//! Session and participant names, and claiming a new session folder without ever
//! overwriting one.
//!
//! A name becomes one folder inside a sessions folder, so it must not be able to point
//! anywhere else: no path separators, no `..`, nothing absolute, nothing hidden.

use std::path::{Path, PathBuf};

use super::error::SessionError;

/// The longest name accepted, in bytes.
pub const MAX_LEN: usize = 100;
/// How many `-2`, `-3`, ... suffixes are tried before giving up.
const MAX_SUFFIX: usize = 10_000;

/// Checks a session or participant name; `what` says which in the error.
pub fn check(what: &'static str, name: &str) -> Result<(), SessionError> {
    let bad = |reason: &'static str| SessionError::BadName { what, name: name.to_owned(), reason };
    if name.is_empty() {
        return Err(bad("it is empty"));
    }
    if name.starts_with('/') || name.starts_with('\\') || name.get(1..2) == Some(":") {
        return Err(bad("it is an absolute path; give a plain name"));
    }
    if name.contains("..") {
        return Err(bad("it contains `..`, which could lead out of the sessions folder"));
    }
    if name.contains(['/', '\\']) {
        return Err(bad("it contains a path separator; a name is one folder, not a path"));
    }
    if name.starts_with('.') {
        return Err(bad("it starts with `.`, which hides the folder"));
    }
    if name.len() > MAX_LEN {
        return Err(bad("it is longer than 100 characters"));
    }
    if !name.chars().all(allowed) {
        return Err(bad(
            "it may only contain ASCII letters and digits, `-`, `_` and `.` (no accents, spaces \
             or other scripts)",
        ));
    }
    Ok(())
}

fn allowed(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')
}

/// A name built from parts that need not be valid names themselves (an episode id from
/// a file name): characters a name cannot hold become `_`.
pub fn derived(parts: &[&str]) -> String {
    let joined = parts.iter().filter(|p| !p.is_empty()).copied().collect::<Vec<_>>().join("-");
    let mut name: String = joined.chars().map(|c| if allowed(c) { c } else { '_' }).collect();
    while name.contains("..") {
        name = name.replace("..", "_");
    }
    let name = name.trim_start_matches('.');
    let mut name: String = name.chars().take(MAX_LEN - 6).collect();
    if name.is_empty() {
        name.push_str("session");
    }
    name
}

/// Creates a new, empty session folder `base` inside `parent` (created if needed); when
/// that name is taken, `base-2`, `base-3`, ... Returns the name used and the folder.
///
/// Each attempt creates the folder itself, so two recordings started at once can never
/// end up in the same folder.
pub fn claim(parent: &Path, base: &str) -> Result<(String, PathBuf), SessionError> {
    check("session name", base)?;
    std::fs::create_dir_all(parent)
        .map_err(|source| SessionError::Create { path: parent.to_owned(), source })?;
    for n in 1..=MAX_SUFFIX {
        let name = if n == 1 { base.to_owned() } else { format!("{base}-{n}") };
        let dir = parent.join(&name);
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok((name, dir)),
            Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(source) => return Err(SessionError::Create { path: dir, source }),
        }
    }
    Err(SessionError::Create {
        path: parent.join(base),
        source: std::io::Error::other("every name up to -10000 is taken"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reason(name: &str) -> String {
        check("session name", name).unwrap_err().to_string()
    }

    #[test]
    fn plain_names_pass() {
        for name in ["p07", "P07-episode_2", "sim-00-mixed-seed3-1", "a.b", "x"] {
            check("participant", name).unwrap();
        }
    }

    #[test]
    fn names_that_could_leave_the_folder_are_refused_with_the_reason() {
        assert!(reason("").contains("empty"));
        assert!(reason("/tmp/x").contains("absolute"));
        assert!(reason("C:x").contains("absolute"));
        assert!(reason("a/b").contains("path separator"));
        assert!(reason("a\\b").contains("path separator"));
        assert!(reason("..").contains("`..`"));
        assert!(reason("a..b").contains("`..`"));
        assert!(reason(".hidden").contains("starts with `.`"));
        assert!(reason(&"x".repeat(101)).contains("longer than 100"));
        assert!(reason("p 07").contains("letters and digits"));
        assert!(reason("p\u{0}").contains("ASCII letters and digits"));
        assert!(
            reason("josé").contains("ASCII letters and digits"),
            "an accent is refused, said so"
        );
        assert_eq!(
            reason("a/b"),
            "bad session name \"a/b\": it contains a path separator; a name is one folder, not a path"
        );
    }

    #[test]
    fn derived_names_are_always_valid() {
        for parts in [&["p1", "episode 2"][..], &["..", "../x"], &["", ""], &[".a", "b/c"]] {
            let name = derived(parts);
            check("session name", &name).unwrap();
        }
        assert_eq!(derived(&["p1", "episode_2"]), "p1-episode_2");
        assert_eq!(derived(&["p1", "my ep"]), "p1-my_ep");
    }

    #[test]
    fn claiming_never_reuses_a_folder() {
        let dir = tempfile::tempdir().unwrap();
        let (first, a) = claim(dir.path(), "p1-e1").unwrap();
        std::fs::write(a.join("keep"), "x").unwrap();
        let (second, b) = claim(dir.path(), "p1-e1").unwrap();
        let (third, _) = claim(dir.path(), "p1-e1").unwrap();
        assert_eq!(
            (first.as_str(), second.as_str(), third.as_str()),
            ("p1-e1", "p1-e1-2", "p1-e1-3")
        );
        assert_ne!(a, b);
        assert_eq!(std::fs::read_to_string(a.join("keep")).unwrap(), "x");
        assert!(claim(dir.path(), "../escape").is_err());
    }
}
