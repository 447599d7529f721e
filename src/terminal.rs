//! Running a view in the terminal: raw mode and the alternate screen, restored on
//! exit and on panic (ratatui's hook), and the mouse reports, stopped on exit and on
//! panic (our hook, chained with ratatui's); the clock is read here and handed to
//! state as ticks.
//!
//! Input, background work and termination signals arrive on one channel ([`Event`]):
//! a thread reads the terminal and sends what it reads, another sends a wake-up when
//! a signal arrives. The loop sleeps on the channel until something arrives (with a
//! timeout only while the screen animates), and draws only after what may have
//! changed the screen, so a still screen costs no CPU.
//!
//! Every terminal command goes through [`run`], and so ends the same way: when the
//! view quits, when SIGINT, SIGTERM or SIGHUP arrives, or when the terminal goes away
//! (a closed pseudo-terminal or a dropped SSH connection: input that hangs up, fails
//! or ends, output that fails). The loop then returns at once with the [`Ending`],
//! the input thread stopped and the terminal restored once without waiting on it, and
//! the command finalises what it records and exits with [`Ending::exit_code`].
//!
//! `ending` says how a command ended; `input` waits for the terminal's input itself.

mod ending;
mod input;

use std::io;
use std::sync::Arc;
use std::sync::Once;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread;
use std::time::{Duration, Instant};

use crossterm::event::{
    self, DisableMouseCapture, EnableMouseCapture, KeyEvent, KeyEventKind, MouseEvent,
};
use ratatui::backend::Backend;
use ratatui::layout::Rect;
use ratatui::{Frame, Terminal};
use signal_hook::consts::SIGWINCH;

pub use self::ending::{Ending, Signals};
use self::input::{TerminalInput, Wait};
use crate::app::action::Action;
use crate::app::work::Message;

/// What the event loop needs of a view.
pub trait Screen {
    /// The action a key asks for, if any.
    fn action_for(&self, key: KeyEvent) -> Option<Action>;
    fn update(&mut self, action: Action);
    fn draw(&self, frame: &mut Frame);
    fn should_quit(&self) -> bool;
    /// Whether time matters now (playback running): the loop ticks it then; a screen
    /// that is not animating sleeps until an event and sees no time pass.
    fn animating(&self) -> bool;
    /// Takes in what background work reported.
    fn receive(&mut self, _message: Message) {}
    /// Performs the work the last updates asked for; the work reports on `events`.
    fn perform(&mut self, _events: &Sender<Event>) {}
    /// Whether the terminal should report the mouse to this screen.
    fn mouse(&self) -> bool {
        false
    }
    /// The action a mouse event asks for on a screen of size `area`, if any.
    fn action_for_mouse(&self, _mouse: MouseEvent, _area: Rect) -> Option<Action> {
        None
    }
}

/// Everything the loop wakes for.
#[derive(Debug)]
pub enum Event {
    Key(KeyEvent),
    /// A click or the wheel (only when the screen takes the mouse).
    Mouse(MouseEvent),
    /// The terminal changed size (the next frame is drawn at the new size).
    Resize,
    /// The terminal went away (hung up, end of input) or reading it failed; the loop
    /// ends with [`Ending::Hangup`].
    InputFailed,
    /// Background work (a training) reported.
    Message(Message),
    /// A live session's reaction source has rows waiting: the tick that follows takes
    /// them in (so a row reaches the belief and the screen without waiting for a timer).
    Reactions,
    /// A termination signal arrived (what it asks is read from [`Signals`]).
    Signal,
}

/// How often the loop wakes while animating.
const ANIMATING_POLL: Duration = Duration::from_millis(40);
/// How long the input thread waits for the terminal before checking it should stop.
const INPUT_POLL: Duration = Duration::from_millis(100);
/// How long crossterm may take to turn bytes already waiting into events.
const READ_WAIT: Duration = Duration::from_millis(1);
/// How long the input thread, and restoring the terminal, may take to finish before
/// the command goes on without them.
const STOP_WAIT: Duration = Duration::from_millis(300);

/// Runs `screen` until it quits, a termination signal arrives or the terminal goes
/// away, and says which. Fails only when the terminal cannot be set up.
pub fn run(screen: &mut dyn Screen) -> io::Result<Ending> {
    let signals = Signals::watch()?;
    let input = TerminalInput::open()?;
    let mut terminal = ratatui::try_init()?;
    if screen.mouse() {
        report_mouse()?;
    }
    let (sender, events) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let work = sender.clone();
    let woken = SignalWake::spawn(sender.clone())?;
    let reader = Worker::spawn("terminal input", read_input(input, sender, Arc::clone(&stop)))?;
    let ending = event_loop(&mut terminal, screen, (&work, &events), &signals);
    stop.store(true, Ordering::Relaxed);
    woken.stop();
    reader.finish_within(STOP_WAIT);
    if let Ok(restoring) = Worker::spawn("terminal restore", move || restore(terminal)) {
        restoring.finish_within(STOP_WAIT);
    }
    Ok(ending)
}

/// Reads the terminal (on its own thread) until `stop` is set, the loop has gone, or
/// the terminal went away (sent once, so a dead terminal cannot spin the loop).
fn read_input(
    input: TerminalInput,
    sender: Sender<Event>,
    stop: Arc<AtomicBool>,
) -> impl FnOnce() + Send + 'static {
    move || {
        while !stop.load(Ordering::Relaxed) {
            let events = match input.wait(INPUT_POLL) {
                Wait::Ready => read_events(),
                Wait::Timeout | Wait::Interrupted => continue,
                Wait::Gone => vec![Event::InputFailed],
            };
            for event in events {
                let failed = matches!(event, Event::InputFailed);
                if sender.send(event).is_err() || failed {
                    return;
                }
            }
        }
    }
}

/// The events in what the terminal sent; a failed read ends them.
fn read_events() -> Vec<Event> {
    let mut events = Vec::new();
    loop {
        let event =
            match event::poll(READ_WAIT).and_then(|ready| ready.then(event::read).transpose()) {
                Ok(None) => return events,
                Ok(Some(event::Event::Key(key))) if key.kind != KeyEventKind::Release => {
                    Event::Key(key)
                }
                Ok(Some(event::Event::Resize(..))) => Event::Resize,
                Ok(Some(event::Event::Mouse(mouse))) => Event::Mouse(mouse),
                Ok(Some(_)) => continue,
                Err(_) => Event::InputFailed,
            };
        let failed = matches!(event, Event::InputFailed);
        events.push(event);
        if failed {
            return events;
        }
    }
}

/// Draws `screen`, then sleeps until an event (or, while it animates, the next tick)
/// and hands it over, until the screen quits, a signal arrives or the terminal goes.
fn event_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    screen: &mut dyn Screen,
    (work, events): (&Sender<Event>, &Receiver<Event>),
    signals: &Signals,
) -> Ending {
    let mut last_tick = Instant::now();
    let mut changed = true;
    loop {
        screen.perform(work);
        if let Some(ending) = signals.received() {
            return ending;
        }
        if screen.should_quit() {
            return Ending::Quit;
        }
        if changed && terminal.draw(|frame| screen.draw(frame)).is_err() {
            return Ending::Hangup;
        }
        let animating = screen.animating();
        let event = if animating {
            events.recv_timeout(ANIMATING_POLL)
        } else {
            events.recv().map_err(|_| RecvTimeoutError::Disconnected)
        };
        changed = match event {
            Ok(event) => match hand_over(terminal, screen, event) {
                Some(changed) => changed,
                None => return Ending::Hangup,
            },
            Err(RecvTimeoutError::Timeout) => false,
            Err(RecvTimeoutError::Disconnected) => return Ending::Hangup,
        };
        let now = Instant::now();
        // A still screen's clock stands: the time it slept does not pass for it.
        let elapsed = if animating { now - last_tick } else { Duration::ZERO };
        screen.update(Action::Tick(elapsed));
        last_tick = now;
        changed |= animating;
    }
}

/// Runs `screen` on `terminal`, woken only by what is sent on `events` (no terminal
/// input, no signals), until it quits: [`run`]'s loop on any backend, for benchmarks.
pub fn run_on<B: Backend>(
    terminal: &mut Terminal<B>,
    screen: &mut dyn Screen,
    (work, events): (&Sender<Event>, &Receiver<Event>),
) -> Ending {
    event_loop(terminal, screen, (work, events), &Signals::unwatched())
}

/// Hands `event` to `screen`; says whether the screen may have changed, or `None` when
/// the terminal went away.
fn hand_over<B: Backend>(
    terminal: &Terminal<B>,
    screen: &mut dyn Screen,
    event: Event,
) -> Option<bool> {
    let action = match event {
        Event::Key(key) => screen.action_for(key),
        Event::Mouse(mouse) => {
            let area = terminal.size().map(|size| Rect::new(0, 0, size.width, size.height));
            area.ok().and_then(|area| screen.action_for_mouse(mouse, area))
        }
        Event::Message(message) => {
            screen.receive(message);
            return Some(true);
        }
        Event::Resize | Event::Reactions => return Some(true),
        Event::Signal => return Some(false),
        Event::InputFailed => return None,
    };
    let used = action.is_some();
    if let Some(action) = action {
        screen.update(action);
    }
    Some(used)
}

/// Whether the terminal was asked to report the mouse and not yet told to stop.
static MOUSE_REPORTED: AtomicBool = AtomicBool::new(false);

/// Asks the terminal to report the mouse. A panic from then on stops the reports
/// before ratatui's hook restores the rest (that hook knows nothing of the mouse, and
/// a shell left receiving mouse reports prints garbage at every click).
fn report_mouse() -> io::Result<()> {
    stop_mouse_reports_on_panic();
    MOUSE_REPORTED.store(true, Ordering::SeqCst);
    crossterm::execute!(io::stdout(), EnableMouseCapture)
}

/// Chains a panic hook (once per process) that stops the mouse reports, then runs the
/// hooks installed before it.
fn stop_mouse_reports_on_panic() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let earlier = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let _ = stop_mouse_reports(&mut io::stdout());
            earlier(info);
        }));
    });
}

/// Tells the terminal on `out` to stop reporting the mouse, if it was asked to.
fn stop_mouse_reports(out: &mut impl io::Write) -> io::Result<()> {
    if MOUSE_REPORTED.swap(false, Ordering::SeqCst) {
        crossterm::execute!(out, DisableMouseCapture)?;
    }
    Ok(())
}

/// Shows the cursor, stops the mouse reports if they were asked for, and leaves raw mode
/// and the alternate screen.
fn restore(mut terminal: ratatui::DefaultTerminal) {
    let _ = stop_mouse_reports(&mut io::stdout());
    if terminal.show_cursor().is_ok() {
        drop(terminal);
    } else {
        // Dropping it would try again and print the failure on standard error, which
        // panics when standard error is the terminal that went away.
        std::mem::forget(terminal);
    }
    let _ = ratatui::try_restore();
}

/// A thread that wakes the sleeping loop for a signal: [`Event::Signal`] for a
/// termination signal (which [`Signals`] records), [`Event::Resize`] for SIGWINCH (the
/// terminal changed size, with no input to tell the input thread).
struct SignalWake {
    handle: signal_hook::iterator::Handle,
    worker: Worker,
}

impl SignalWake {
    fn spawn(sender: Sender<Event>) -> io::Result<Self> {
        let mut signals = signal_hook::iterator::Signals::new(ending::TERMINATION)?;
        signals.add_signal(SIGWINCH)?;
        let handle = signals.handle();
        let worker = Worker::spawn("signal wake", move || {
            for signal in signals.forever() {
                let event = if signal == SIGWINCH { Event::Resize } else { Event::Signal };
                if sender.send(event).is_err() {
                    return;
                }
            }
        })?;
        Ok(Self { handle, worker })
    }

    /// Stops the thread (and with it the wake-ups' signal handlers).
    fn stop(self) {
        self.handle.close();
        self.worker.finish_within(STOP_WAIT);
    }
}

/// A thread whose end can be waited for with a time limit.
struct Worker {
    handle: thread::JoinHandle<()>,
    /// Disconnected when the thread ends.
    done: Receiver<()>,
}

impl Worker {
    fn spawn(name: &str, work: impl FnOnce() + Send + 'static) -> io::Result<Self> {
        let (ended, done) = mpsc::channel();
        let handle = thread::Builder::new().name(name.to_owned()).spawn(move || {
            work();
            drop(ended);
        })?;
        Ok(Self { handle, done })
    }

    /// Joins the thread if it ends within `wait`: a terminal that stopped reading (a
    /// stalled connection) must not keep the command from finishing what it records.
    /// A thread still going then ends with the process.
    fn finish_within(self, wait: Duration) {
        if self.done.recv_timeout(wait) == Err(RecvTimeoutError::Disconnected) {
            let _ = self.handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use crossterm::event::{KeyCode, KeyModifiers};
    use ratatui::backend::TestBackend;

    use super::*;

    /// A screen that counts its frames and records the ticks it is given.
    #[derive(Default)]
    struct Still {
        frames: Cell<usize>,
        ticks: Vec<Duration>,
        quit: bool,
    }

    impl Screen for Still {
        fn action_for(&self, key: KeyEvent) -> Option<Action> {
            match key.code {
                KeyCode::Char(' ') => Some(Action::TogglePlay),
                KeyCode::Char('q') => Some(Action::Quit),
                _ => None,
            }
        }

        fn update(&mut self, action: Action) {
            match action {
                Action::Tick(elapsed) => self.ticks.push(elapsed),
                Action::Quit => self.quit = true,
                _ => {}
            }
        }

        fn draw(&self, _frame: &mut Frame) {
            self.frames.set(self.frames.get() + 1);
        }

        fn should_quit(&self) -> bool {
            self.quit
        }

        fn animating(&self) -> bool {
            false
        }
    }

    fn key(c: char) -> Event {
        Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
    }

    #[test]
    fn a_still_screen_is_drawn_only_after_what_may_change_it_and_sees_no_time_pass() {
        let mut terminal = Terminal::new(TestBackend::new(20, 5)).unwrap();
        let mut screen = Still::default();
        let (sender, events) = mpsc::channel();
        for event in [key('x'), key(' '), Event::Signal, Event::Resize, key('x'), key('q')] {
            sender.send(event).unwrap();
        }
        let ending =
            event_loop(&mut terminal, &mut screen, (&sender, &events), &Signals::unwatched());
        assert_eq!(ending, Ending::Quit);
        assert_eq!(screen.frames.get(), 3, "the first frame, after the space and the resize");
        assert_eq!(screen.ticks, vec![Duration::ZERO; 6], "a still tick after each event");
    }

    #[test]
    fn reactions_waiting_wake_a_sleeping_loop_for_a_tick_and_a_frame() {
        let mut terminal = Terminal::new(TestBackend::new(20, 5)).unwrap();
        let mut screen = Still::default();
        let (sender, events) = mpsc::channel();
        for event in [Event::Reactions, Event::Reactions, key('q')] {
            sender.send(event).unwrap();
        }
        assert_eq!(run_on(&mut terminal, &mut screen, (&sender, &events)), Ending::Quit);
        assert_eq!(screen.frames.get(), 3, "the first frame, then one after each");
        assert_eq!(screen.ticks.len(), 3, "a tick after each event");
    }

    #[test]
    fn the_terminal_going_away_ends_a_sleeping_loop() {
        let mut terminal = Terminal::new(TestBackend::new(20, 5)).unwrap();
        let mut screen = Still::default();
        let (sender, events) = mpsc::channel();
        sender.send(Event::InputFailed).unwrap();
        let ending =
            event_loop(&mut terminal, &mut screen, (&sender, &events), &Signals::unwatched());
        assert_eq!(ending, Ending::Hangup);
    }

    #[test]
    fn a_termination_signal_or_a_resize_wakes_the_loop() {
        let (sender, events) = mpsc::channel();
        let woken = SignalWake::spawn(sender).unwrap();
        signal_hook::low_level::raise(signal_hook::consts::SIGHUP).unwrap();
        let woke = events.recv_timeout(Duration::from_secs(10));
        signal_hook::low_level::raise(SIGWINCH).unwrap();
        let resized = events.recv_timeout(Duration::from_secs(10));
        woken.stop();
        assert!(matches!(woke, Ok(Event::Signal)), "{woke:?}");
        assert!(matches!(resized, Ok(Event::Resize)), "{resized:?}");
    }

    #[test]
    fn the_mouse_reports_are_stopped_once_when_they_were_asked_for_and_on_a_panic() {
        let mut stop = Vec::new();
        crossterm::execute!(stop, DisableMouseCapture).unwrap();
        assert!(String::from_utf8_lossy(&stop).contains("\x1b[?1000l"), "{stop:?}");
        let mut out = Vec::new();
        stop_mouse_reports(&mut out).unwrap();
        assert!(out.is_empty(), "never asked for");
        MOUSE_REPORTED.store(true, Ordering::SeqCst);
        stop_mouse_reports(&mut out).unwrap();
        assert_eq!(out, stop);
        stop_mouse_reports(&mut out).unwrap();
        assert_eq!(out, stop, "stopped once");
        stop_mouse_reports_on_panic();
        MOUSE_REPORTED.store(true, Ordering::SeqCst);
        let panicked: thread::Result<()> =
            std::panic::catch_unwind(|| panic!("a panic while the mouse is reported"));
        assert!(panicked.is_err());
        assert!(!MOUSE_REPORTED.load(Ordering::SeqCst), "the panic hook stopped the reports");
    }
}
