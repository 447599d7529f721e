//! How a command that shows or records something comes to an end: the user quits,
//! the terminal goes away, or a termination signal arrives.

use std::io;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

/// Why a view's loop (or a headless run) ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    /// The view asked to stop: the user quit, or its work is done.
    Quit,
    /// The terminal went away: SIGHUP, or its input or output failed (a closed
    /// pseudo-terminal, a dropped SSH connection).
    Hangup,
    /// SIGTERM.
    Terminated,
    /// SIGINT.
    Interrupted,
}

impl Ending {
    /// The process's exit status: 0 after a quit, else 128 plus the signal's number,
    /// as a shell reports a process that signal ended (129 for a hangup).
    pub fn exit_code(self) -> ExitCode {
        ExitCode::from(self.status())
    }

    fn status(self) -> u8 {
        let signal = match self {
            Self::Quit => return 0,
            Self::Hangup => SIGHUP,
            Self::Terminated => SIGTERM,
            Self::Interrupted => SIGINT,
        };
        128 + signal as u8
    }

    /// Why a recording this ended was stopped, as stored in its session.
    pub fn reason(self) -> &'static str {
        match self {
            Self::Quit => "stopped by the user",
            Self::Hangup => "hangup",
            Self::Terminated | Self::Interrupted => "stopped by a signal",
        }
    }

    fn of_signal(signal: usize) -> Option<Self> {
        match i32::try_from(signal).ok()? {
            SIGHUP => Some(Self::Hangup),
            SIGTERM => Some(Self::Terminated),
            SIGINT => Some(Self::Interrupted),
            _ => None,
        }
    }
}

/// The signals that end a command.
pub(super) const TERMINATION: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];

/// The termination signals (SIGINT, SIGTERM, SIGHUP), caught for the whole process
/// so that every command ends through its own loop and finalises what it records.
#[derive(Debug, Clone)]
pub struct Signals {
    last: Arc<AtomicUsize>,
}

impl Signals {
    /// Starts catching the signals (once per process; later calls share the same
    /// record). A command calls this before it starts work, so that none is missed.
    pub fn watch() -> io::Result<Self> {
        static WATCHED: OnceLock<Signals> = OnceLock::new();
        if let Some(signals) = WATCHED.get() {
            return Ok(signals.clone());
        }
        let last = Arc::new(AtomicUsize::new(0));
        for signal in TERMINATION {
            signal_hook::flag::register_usize(signal, Arc::clone(&last), signal as usize)?;
        }
        Ok(WATCHED.get_or_init(|| Self { last }).clone())
    }

    /// A record no signal reaches, for loops that take none ([`super::run_on`]).
    pub(super) fn unwatched() -> Self {
        Self { last: Arc::new(AtomicUsize::new(0)) }
    }

    /// How the most recent signal asks the command to end, if one arrived.
    pub fn received(&self) -> Option<Ending> {
        Ending::of_signal(self.last.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_end_with_the_status_a_shell_reports_for_them() {
        assert_eq!(Ending::Quit.status(), 0);
        assert_eq!(Ending::Hangup.status(), 129);
        assert_eq!(Ending::Interrupted.status(), 130);
        assert_eq!(Ending::Terminated.status(), 143);
        assert_eq!(Ending::of_signal(SIGHUP as usize), Some(Ending::Hangup));
        assert_eq!(Ending::of_signal(0), None);
        assert_eq!(Ending::Hangup.reason(), "hangup");
    }

    #[test]
    fn a_signal_raised_is_received_and_watching_twice_shares_the_record() {
        let signals = Signals::watch().unwrap();
        let again = Signals::watch().unwrap();
        assert!(Arc::ptr_eq(&signals.last, &again.last));
        signal_hook::low_level::raise(SIGHUP).unwrap();
        assert_eq!(signals.received(), Some(Ending::Hangup));
    }
}
