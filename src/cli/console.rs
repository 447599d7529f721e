//! Standard output and error, files written once, and whether there is a terminal:
//! how every command speaks and writes.

use std::io::Write as _;
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};

/// Prints a line on standard output (see [`show`]).
pub(super) fn say(text: &str) {
    show(&format!("{text}\n"));
}

/// Prints text on standard output, ignoring a closed one: a reader that stopped early
/// (`| head -1`) or a terminal that is gone is no reason to panic or to stop the work.
pub(super) fn show(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

/// Prints a line on standard error, ignoring a closed one (the terminal is gone).
pub(super) fn warn(text: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

/// Refuses an output folder that holds data of another kind: a session, a folder of
/// sessions, or a training run. What a command writes never lands among them.
pub(super) fn check_out_folder(out: &Path) -> Result<()> {
    let holds = |dir: &Path, file: &str| dir.join(file).is_file();
    let kind = if holds(out, "session.json") {
        Some("a session (it holds session.json)")
    } else if holds(out, "run.json") {
        Some("a training run (it holds run.json)")
    } else {
        let entries = std::fs::read_dir(out).into_iter().flatten().flatten();
        entries
            .map(|entry| entry.path())
            .any(|dir| dir.is_dir() && holds(&dir, "session.json"))
            .then_some("a sessions folder (its folders hold session.json)")
    };
    match kind {
        Some(kind) => anyhow::bail!(
            "--out {} is {kind}: choose another folder, results never go among them",
            out.display()
        ),
        None => Ok(()),
    }
}

/// Writes a file that must not exist yet: results are never overwritten.
pub(super) fn write_new_file(path: &Path, contents: &[u8]) -> Result<()> {
    let mut file =
        std::fs::OpenOptions::new().write(true).create_new(true).open(path).with_context(|| {
            format!("creating {} (existing files are never overwritten)", path.display())
        })?;
    file.write_all(contents).with_context(|| format!("writing {}", path.display()))
}

/// Writes a command's output to standard output through a buffer; a reader that stops
/// early (`| head`) is not an error. `what` names the output in error messages.
pub(super) fn print_stdout(
    what: &str,
    write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<ExitCode> {
    stream_stdout(what, |out| Ok(write(out)?))
}

/// [`print_stdout`] for output written while it is computed: an error of the
/// computation (any but an I/O error of writing) ends the output, keeps what was written
/// before it and is returned as it is.
pub(super) fn stream_stdout(
    what: &str,
    write: impl FnOnce(&mut dyn std::io::Write) -> Result<()>,
) -> Result<ExitCode> {
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let written = write(&mut out);
    let flushed = out.flush();
    let error = match (written, flushed) {
        (Ok(()), Ok(())) => return Ok(ExitCode::SUCCESS),
        (Err(error), _) => error,
        (Ok(()), Err(error)) => error.into(),
    };
    match error.downcast_ref::<std::io::Error>().map(std::io::Error::kind) {
        Some(std::io::ErrorKind::BrokenPipe) => Ok(ExitCode::SUCCESS),
        Some(_) => Err(error.context(format!("cannot write the {what} to standard output"))),
        None => Err(error),
    }
}

/// Refuses to open a terminal view without a terminal (under a script, cron or a pipe),
/// before anything is created; `instead` says how to run without one, where there is a
/// way.
pub(super) fn require_terminal(instead: Option<&str>) -> Result<()> {
    use std::io::IsTerminal as _;
    let input = std::io::stdin().is_terminal()
        || std::fs::OpenOptions::new().read(true).write(true).open("/dev/tty").is_ok();
    if input && std::io::stdout().is_terminal() {
        return Ok(());
    }
    match instead {
        Some(instead) => anyhow::bail!("needs a terminal; use {instead}"),
        None => anyhow::bail!("needs a terminal (standard output is not one)"),
    }
}

/// Lines on what a command left out of its input, held back until it is known whether
/// the command goes on: said when it does, put under its error when it fails, so that
/// the error's one line comes first and is never buried under a hundred others.
#[derive(Debug, Default)]
pub(super) struct LeftOut(Vec<String>);

impl LeftOut {
    pub fn new(lines: Vec<String>) -> Self {
        Self(lines)
    }

    pub fn extend(&mut self, lines: impl IntoIterator<Item = String>) {
        self.0.extend(lines);
    }

    /// Says the lines on standard error: the command goes on.
    pub fn say(self) {
        for line in self.0 {
            warn(&line);
        }
    }

    /// `error` on its one line, then `details` and these lines under it, indented.
    pub fn under(self, error: impl Into<anyhow::Error>, details: Vec<String>) -> anyhow::Error {
        let error = error.into();
        let lines: Vec<String> = details.into_iter().chain(self.0).collect();
        if lines.is_empty() {
            return error;
        }
        anyhow::anyhow!("{}\n  {}", error_report(&error), lines.join("\n  "))
    }

    /// `result`'s value, the lines said; or its error with the lines under it.
    pub fn after<T, E: Into<anyhow::Error>>(self, result: Result<T, E>) -> Result<T> {
        match result {
            Ok(value) => {
                self.say();
                Ok(value)
            }
            Err(error) => Err(self.under(error, Vec::new())),
        }
    }
}

/// The error and its causes on one line (see [`crate::report::one_line`]).
pub(crate) fn error_report(error: &anyhow::Error) -> String {
    crate::report::one_line(error.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_quoted_is_not_repeated() {
        let io = std::io::Error::other("disk full");
        let quoting = anyhow::Error::new(crate::mapping::MappingError::Io {
            path: "a.json".into(),
            source: io,
        });
        assert_eq!(error_report(&quoting.context("saving")), "saving: a.json: disk full");
        let plain = anyhow::anyhow!("bad digit").context("reading x.record");
        assert_eq!(error_report(&plain), "reading x.record: bad digit");
    }

    #[test]
    fn what_was_left_out_goes_under_the_error_it_explains() {
        let left_out = LeftOut::new(vec!["left out: a".to_owned(), "left out: b".to_owned()]);
        let error = anyhow::anyhow!("too few").context("training");
        let message = error_report(&left_out.under(error, vec!["needs 3".to_owned()]));
        assert_eq!(message, "training: too few\n  needs 3\n  left out: a\n  left out: b");
        let alone = LeftOut::default().under(anyhow::anyhow!("too few"), Vec::new());
        assert_eq!(error_report(&alone), "too few");
        let kept: Result<u8> = LeftOut::default().after(Ok::<u8, anyhow::Error>(3));
        assert_eq!(kept.unwrap(), 3);
    }
}
