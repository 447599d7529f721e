//! Waiting for the terminal's input ourselves, so a terminal that went away is seen
//! at once: crossterm's reader, given a hung-up terminal, would read end of input
//! over and over.

use std::fs::File;
use std::io::{self, IsTerminal};
use std::os::fd::{AsFd, BorrowedFd};
use std::time::Duration;

use rustix::event::{PollFd, PollFlags, Timespec, poll};

/// The terminal the keys come from: standard input when it is one, else
/// `/dev/tty` (as crossterm reads it).
pub(super) enum TerminalInput {
    Stdin,
    Tty(File),
}

/// What waiting for input found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Wait {
    /// Bytes to read.
    Ready,
    /// Nothing came within the timeout.
    Timeout,
    /// A signal arrived meanwhile.
    Interrupted,
    /// The terminal hung up or cannot be waited on.
    Gone,
}

impl TerminalInput {
    pub(super) fn open() -> io::Result<Self> {
        if io::stdin().is_terminal() {
            Ok(Self::Stdin)
        } else {
            File::open("/dev/tty").map(Self::Tty)
        }
    }

    /// Waits up to `timeout` for input.
    pub(super) fn wait(&self, timeout: Duration) -> Wait {
        wait_on(self.fd(), timeout)
    }

    fn fd(&self) -> BorrowedFd<'_> {
        match self {
            Self::Stdin => rustix::stdio::stdin(),
            Self::Tty(file) => file.as_fd(),
        }
    }
}

fn wait_on(fd: BorrowedFd<'_>, timeout: Duration) -> Wait {
    let mut fds = [PollFd::from_borrowed_fd(fd, PollFlags::IN)];
    // Only a wait of billions of years does not fit: a second is as good then.
    let timeout = Timespec::try_from(timeout).unwrap_or(Timespec { tv_sec: 1, tv_nsec: 0 });
    match poll(&mut fds, Some(&timeout)) {
        Err(rustix::io::Errno::INTR) => Wait::Interrupted,
        Err(_) => Wait::Gone,
        Ok(_) => {
            let found = fds[0].revents();
            if found.intersects(PollFlags::HUP | PollFlags::ERR | PollFlags::NVAL) {
                Wait::Gone
            } else if found.contains(PollFlags::IN) {
                Wait::Ready
            } else {
                Wait::Timeout
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::os::unix::net::UnixStream;

    #[test]
    fn input_waiting_is_ready_then_gone_when_the_other_side_closes() {
        let (mut near, far) = UnixStream::pair().unwrap();
        let short = Duration::from_millis(1);
        assert_eq!(wait_on(far.as_fd(), short), Wait::Timeout);
        near.write_all(b"q").unwrap();
        assert_eq!(wait_on(far.as_fd(), short), Wait::Ready);
        drop(near);
        assert_eq!(wait_on(far.as_fd(), short), Wait::Gone);
    }
}
