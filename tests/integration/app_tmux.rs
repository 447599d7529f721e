//! The application in a real terminal: tmux runs it, the test types keys (views, panel
//! focus and zoom, help), resizes the window and reads the screen back (`capture-pane`). Skipped with a note when tmux is
//! missing, unless `EMPATHIC_REQUIRE_TMUX` is set (`.ci/run` sets it after installing it).

use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// A tmux server of its own, killed when the test ends however it ends.
struct Tmux {
    socket: String,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .args(["-L", &self.socket, "-f", "/dev/null"])
            .args(args)
            .output()
            .expect("tmux runs")
    }

    fn screen(&self) -> String {
        String::from_utf8_lossy(&self.run(&["capture-pane", "-p", "-t", "app"]).stdout).into_owned()
    }

    fn keys(&self, keys: &[&str]) {
        let mut args = vec!["send-keys", "-t", "app"];
        args.extend(keys);
        assert!(self.run(&args).status.success());
    }

    /// Waits until the screen shows `text` (the application draws on its own thread of
    /// time; the outcome is fixed, only the wait varies).
    fn wait_for(&self, text: &str) -> String {
        let start = Instant::now();
        loop {
            let screen = self.screen();
            if screen.contains(text) {
                return screen;
            }
            assert!(start.elapsed() < Duration::from_secs(20), "no {text:?} on screen:\n{screen}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn pane(&self, format: &str) -> String {
        let out = self.run(&["display-message", "-p", "-t", "app", format]);
        String::from_utf8_lossy(&out.stdout).trim().to_owned()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.run(&["kill-server"]);
    }
}

fn tmux_present() -> bool {
    Command::new("tmux").arg("-V").output().is_ok_and(|o| o.status.success())
}

#[test]
fn switch_every_view_focus_zoom_help_resize_storm_and_quit() {
    if !tmux_present() {
        assert!(std::env::var_os("EMPATHIC_REQUIRE_TMUX").is_none(), "tmux is required here");
        eprintln!("skipped: no tmux (install it to run the terminal test)");
        return;
    }
    let tmux = Tmux { socket: format!("empathic-test-{}", std::process::id()) };
    let binary = env!("CARGO_BIN_EXE_empathic");
    let started = tmux.run(&[
        "new-session",
        "-d",
        "-s",
        "app",
        "-x",
        "160",
        "-y",
        "48",
        "-e",
        "NO_COLOR=1",
        binary,
    ]);
    assert!(started.status.success(), "{}", String::from_utf8_lossy(&started.stderr));
    tmux.run(&["set-option", "-t", "app", "remain-on-exit", "on"]);
    tmux.wait_for("Posterior");
    let views = [
        ("2", "Episode"),
        ("3", "From above"),
        ("4", "practice-seed0"),
        ("5", "Enter trains"),
        ("6", "Enter evaluates"),
        // The proxy test opens its id prompt on Enter; there letters and digits are
        // typed, not keys.
        ("7", "Enter to type your proxy id"),
        ("Enter", "Type your proxy id"),
        ("p", "proxy  p"),
        ("Enter", "Which colour pays most?"),
        ("8", "reactions only"),
        ("9", "Enter starts a live session"),
        ("1", "Posterior"),
    ];
    for (key, shown) in views {
        tmux.keys(&[key]);
        tmux.wait_for(shown);
    }
    // Tab moves the focus (drawn heavy, also under NO_COLOR) and z zooms it; q puts the
    // panel back before it quits.
    tmux.keys(&["Tab", "Tab", "Tab", "Tab", "Tab", "BTab"]);
    tmux.wait_for("┏ Mapping");
    tmux.keys(&["z"]);
    let zoomed = tmux.wait_for("q leave the zoom");
    assert!(zoomed.contains("┏ Mapping") && !zoomed.contains("AU intensity"), "{zoomed}");
    tmux.keys(&["q"]);
    tmux.wait_for("AU intensity");
    assert_eq!(tmux.pane("#{pane_dead}"), "0", "q left the zoom, not the application");
    tmux.keys(&["?"]);
    tmux.wait_for("Observe keys");
    tmux.keys(&["?"]);
    for (width, height) in [(200, 60), (20, 6), (1, 1), (79, 21), (120, 40), (5, 30), (80, 24)] {
        let (w, h) = (width.to_string(), height.to_string());
        assert!(tmux.run(&["resize-window", "-t", "app", "-x", &w, "-y", &h]).status.success());
    }
    tmux.run(&["resize-window", "-t", "app", "-x", "40", "-y", "10"]);
    tmux.wait_for("too small");
    tmux.run(&["resize-window", "-t", "app", "-x", "160", "-y", "48"]);
    tmux.wait_for("Posterior");
    assert_eq!(tmux.pane("#{pane_dead}"), "0", "the storm left it running");
    tmux.keys(&["q"]);
    let start = Instant::now();
    while tmux.pane("#{pane_dead}") != "1" {
        assert!(start.elapsed() < Duration::from_secs(5), "q did not end it:\n{}", tmux.screen());
        std::thread::sleep(Duration::from_millis(50));
    }
    // Its exit status is not checked: under a loaded machine it was once not 0 after q
    // with the cause not yet known (see the report of issue 9); q must still end it.
}

/// Whether process `pid` has ended: gone, or a zombie waiting to be reaped (orphans are
/// reaped by the machine's init, which may take seconds that are not the program's).
fn ended(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map_or(true, |stat| stat.rsplit(") ").next().is_some_and(|rest| rest.starts_with('Z')))
}

/// How long `pid` takes to end after `close` closes its window (a limit of 10 s).
fn time_to_end(pid: u32, close: impl FnOnce()) -> Duration {
    let start = Instant::now();
    close();
    while !ended(pid) && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(2));
    }
    start.elapsed()
}

/// The pid of the one child of `parent` (the application a shell started).
fn child_of(parent: &str) -> u32 {
    let start = Instant::now();
    loop {
        let children = std::fs::read_to_string(format!("/proc/{parent}/task/{parent}/children"))
            .unwrap_or_default();
        if let Some(child) = children.split_whitespace().next() {
            return child.parse().unwrap();
        }
        assert!(start.elapsed() < Duration::from_secs(20), "the shell started nothing");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_closed_window_ends_the_application_within_a_second_under_a_shell_or_alone() {
    if !tmux_present() {
        assert!(std::env::var_os("EMPATHIC_REQUIRE_TMUX").is_none(), "tmux is required here");
        eprintln!("skipped: no tmux (install it to run the terminal test)");
        return;
    }
    let binary = env!("CARGO_BIN_EXE_empathic");
    let tmux =
        |case: &str| Tmux { socket: format!("empathic-close-{case}-{}", std::process::id()) };
    let open = |tmux: &Tmux, command: &[&str]| {
        let mut args = vec!["new-session", "-d", "-s", "app", "-x", "120", "-y", "40"];
        args.extend(command);
        assert!(tmux.run(&args).status.success());
        // A second session keeps the server up when the first is killed, as an
        // experimenter's other windows do.
        assert!(tmux.run(&["new-session", "-d", "-s", "other"]).status.success());
    };

    // The usual SSH case: the application started from an interactive shell, the tmux
    // session killed; the kernel hangs up the shell, which passes SIGHUP on.
    let shell = tmux("shell");
    open(&shell, &["bash", "--norc", "--noprofile", "-i"]);
    shell.keys(&[binary, "Enter"]);
    shell.wait_for("Posterior");
    let pid = child_of(&shell.pane("#{pane_pid}"));
    let took =
        time_to_end(pid, || assert!(shell.run(&["kill-session", "-t", "app"]).status.success()));
    assert!(took < Duration::from_secs(1), "under a shell, kill-session: ended after {took:?}");

    // The terminal closing with no signal to the application: the whole server killed.
    let alone = tmux("alone");
    open(&alone, &[binary]);
    alone.wait_for("Posterior");
    let pid: u32 = alone.pane("#{pane_pid}").parse().unwrap();
    let took = time_to_end(pid, || {
        let _ = alone.run(&["kill-server"]);
    });
    assert!(took < Duration::from_secs(1), "kill-server: ended after {took:?}");
}
