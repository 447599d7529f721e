//! A command on a real pseudo-terminal that is its controlling terminal (as over SSH
//! or in tmux), typed into, read, closed and signalled as a user's terminal is.

use std::fs::File;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

use rustix::fs::{OFlags, fcntl_setfl};
use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};
use rustix::termios::{Winsize, tcsetwinsize};

/// How long a command may take to start doing what a test waits for (a loaded CI
/// machine builds and runs other tests meanwhile).
const START_TIMEOUT: Duration = Duration::from_secs(30);
/// How long a command may take to exit once its terminal is gone (the 1 s,
/// with room for a loaded machine).
const EXIT_TIMEOUT: Duration = Duration::from_secs(2);
const POLL: Duration = Duration::from_millis(10);

/// A command running on a pseudo-terminal of its own.
pub struct OnPty {
    master: Option<OwnedFd>,
    child: Child,
    /// Everything the command drew.
    pub screen: Vec<u8>,
}

impl OnPty {
    /// Starts the binary with `args` in a new session whose controlling terminal is a
    /// fresh 100x40 pseudo-terminal.
    pub fn start(args: &[&str]) -> Self {
        Self::launch(args, &[], None)
    }

    /// `study run STUDY` for participant p1 into `sessions`, no tail after an episode,
    /// with `extra` arguments.
    pub fn study_run(study: &Path, sessions: &Path, extra: &[&str]) -> Self {
        let (study, sessions) = (study.to_str().unwrap(), sessions.to_str().unwrap());
        let mut args = vec!["study", "run", study, "--participant", "p1", "--sessions", sessions];
        args.extend(["--tail", "0"]);
        args.extend(extra);
        Self::start(&args)
    }

    /// [`OnPty::start`] in the folder `dir`, with environment variables `envs` set.
    pub fn start_in(dir: &Path, args: &[&str], envs: &[(&str, &str)]) -> Self {
        Self::launch(args, envs, Some(dir))
    }

    fn launch(args: &[&str], envs: &[(&str, &str)], dir: Option<&Path>) -> Self {
        let master = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY | OpenptFlags::CLOEXEC)
            .expect("a pseudo-terminal");
        grantpt(&master).unwrap();
        unlockpt(&master).unwrap();
        let name = ptsname(&master, Vec::new()).unwrap();
        let size = Winsize { ws_row: 40, ws_col: 100, ws_xpixel: 0, ws_ypixel: 0 };
        tcsetwinsize(&master, size).unwrap();
        fcntl_setfl(&master, OFlags::NONBLOCK).unwrap();
        let terminal = File::options().read(true).write(true).open(name.to_str().unwrap()).unwrap();
        // `setsid --ctty` makes the terminal the controlling one, so closing it sends
        // SIGHUP as a dropped connection does; it execs the binary, same process.
        let mut command = Command::new("setsid");
        if let Some(dir) = dir {
            command.current_dir(dir);
        }
        let child = command
            .arg("--ctty")
            .arg(env!("CARGO_BIN_EXE_empathic"))
            .args(args)
            .env("TERM", "xterm-256color")
            .envs(envs.iter().copied())
            .stdin(terminal.try_clone().unwrap())
            .stdout(terminal.try_clone().unwrap())
            .stderr(terminal)
            .spawn()
            .expect("setsid (util-linux) runs");
        Self { master: Some(master), child, screen: Vec::new() }
    }

    /// Reads what the command drew, so it never waits on a full terminal.
    pub fn drain(&mut self) {
        let Some(master) = &self.master else { return };
        let mut buffer = [0u8; 16 * 1024];
        while let Ok(read @ 1..) = rustix::io::read(master, &mut buffer) {
            self.screen.extend_from_slice(&buffer[..read]);
        }
    }

    /// Types `keys` on the terminal.
    pub fn type_keys(&mut self, keys: &str) {
        let master = self.master.as_ref().expect("the terminal is open");
        rustix::io::write(master, keys.as_bytes()).unwrap();
    }

    /// Waits until `ready` holds, reading the terminal meanwhile.
    pub fn wait_for(&mut self, what: &str, mut ready: impl FnMut(&Self) -> bool) {
        let deadline = Instant::now() + START_TIMEOUT;
        loop {
            self.drain();
            if ready(self) {
                return;
            }
            assert!(self.child.try_wait().unwrap().is_none(), "the command ended before {what}");
            assert!(Instant::now() < deadline, "{what} did not happen");
            std::thread::sleep(POLL);
        }
    }

    /// Whether the command has drawn `text`.
    pub fn shows(&self, text: &str) -> bool {
        String::from_utf8_lossy(&self.screen).contains(text)
    }

    /// Closes the terminal, as a dropped SSH connection or `tmux kill-session` does.
    pub fn close(&mut self) {
        self.master = None;
    }

    pub fn signal(&self, name: &str) {
        let mut kill = Command::new("kill");
        kill.arg(format!("-{name}")).arg(self.child.id().to_string());
        assert!(kill.status().unwrap().success());
    }

    /// The command's exit status, which must come within [`EXIT_TIMEOUT`].
    pub fn exit_status(&mut self) -> ExitStatus {
        let deadline = Instant::now() + EXIT_TIMEOUT;
        loop {
            self.drain();
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < deadline, "still running {EXIT_TIMEOUT:?} later");
            std::thread::sleep(POLL);
        }
    }
}

impl Drop for OnPty {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The session folders inside `sessions`, by name.
pub fn session_dirs(sessions: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(sessions) else { return Vec::new() };
    let mut dirs: Vec<PathBuf> =
        entries.map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    dirs.sort();
    dirs
}

/// Lines in a session's timeline so far.
pub fn timeline_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("timeline.jsonl")).map_or(0, |t| t.lines().count())
}
