//! Running a view in the terminal: raw mode and the alternate screen, restored on
//! exit and on panic (ratatui's hook); the clock is read here and handed to state as
//! ticks.
//!
//! Input and background work arrive on one channel ([`Event`]): a thread reads the
//! terminal and sends what it reads; the loop waits on the channel, so it sleeps
//! while nothing happens and wakes at once for a key.
//!
//! Every terminal command goes through [`run`], and so ends the same way: when the
//! view quits, when SIGINT, SIGTERM or SIGHUP arrives, or when the terminal goes away
//! (a closed pseudo-terminal or a dropped SSH connection: input that hangs up, fails
//! or ends, output that fails). The loop then returns at once with the [`Ending`],
//! the input thread stopped and the terminal restored once without waiting on it, and
//! the command finalises what it records and exits with [`Ending::exit_code`].

mod ending;
mod input;

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread;
use std::time::{Duration, Instant};

use crossterm::event::{
    self, DisableMouseCapture, EnableMouseCapture, KeyEvent, KeyEventKind, MouseEvent,
};
use ratatui::Frame;
use ratatui::layout::Rect;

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
    /// Whether time matters now (playback running): ticks come faster then.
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
}

/// How often the loop wakes while animating, and while idle.
const ANIMATING_POLL: Duration = Duration::from_millis(40);
const IDLE_POLL: Duration = Duration::from_millis(250);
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
    let mouse = screen.mouse();
    if mouse {
        crossterm::execute!(io::stdout(), EnableMouseCapture)?;
    }
    let (sender, events) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let work = sender.clone();
    let reader = Worker::spawn("terminal input", read_input(input, sender, Arc::clone(&stop)))?;
    let ending = event_loop(&mut terminal, screen, (&work, &events), &signals);
    stop.store(true, Ordering::Relaxed);
    reader.finish_within(STOP_WAIT);
    if let Ok(restoring) = Worker::spawn("terminal restore", move || restore(terminal, mouse)) {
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

fn event_loop(
    terminal: &mut ratatui::DefaultTerminal,
    screen: &mut dyn Screen,
    (work, events): (&Sender<Event>, &Receiver<Event>),
    signals: &Signals,
) -> Ending {
    let mut last_tick = Instant::now();
    loop {
        screen.perform(work);
        if let Some(ending) = signals.received() {
            return ending;
        }
        if screen.should_quit() {
            return Ending::Quit;
        }
        if terminal.draw(|frame| screen.draw(frame)).is_err() {
            return Ending::Hangup;
        }
        let timeout = if screen.animating() { ANIMATING_POLL } else { IDLE_POLL };
        match events.recv_timeout(timeout) {
            Ok(Event::Key(key)) => {
                if let Some(action) = screen.action_for(key) {
                    screen.update(action);
                }
            }
            Ok(Event::Mouse(mouse)) => {
                let area = terminal.size().map(|size| Rect::new(0, 0, size.width, size.height));
                if let Some(action) =
                    area.ok().and_then(|area| screen.action_for_mouse(mouse, area))
                {
                    screen.update(action);
                }
            }
            Ok(Event::Message(message)) => screen.receive(message),
            Ok(Event::Resize) | Err(RecvTimeoutError::Timeout) => {}
            Ok(Event::InputFailed) | Err(RecvTimeoutError::Disconnected) => {
                return Ending::Hangup;
            }
        }
        let now = Instant::now();
        screen.update(Action::Tick(now - last_tick));
        last_tick = now;
    }
}

/// Shows the cursor, stops the mouse reports if they were asked for, and leaves raw mode
/// and the alternate screen.
fn restore(mut terminal: ratatui::DefaultTerminal, mouse: bool) {
    if mouse {
        let _ = crossterm::execute!(io::stdout(), DisableMouseCapture);
    }
    if terminal.show_cursor().is_ok() {
        drop(terminal);
    } else {
        // Dropping it would try again and print the failure on standard error, which
        // panics when standard error is the terminal that went away.
        std::mem::forget(terminal);
    }
    let _ = ratatui::try_restore();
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
