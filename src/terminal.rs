//! Running a view in the terminal: raw mode and the alternate screen, restored on
//! exit, on panic (ratatui's hook) and on SIGINT, SIGTERM and SIGHUP (a dropped SSH
//! connection); the clock is read here and handed to state as ticks.
//!
//! Input and background work arrive on one channel ([`Event`]): a thread reads the
//! terminal and sends what it reads; the loop waits on the channel, so it sleeps
//! while nothing happens and wakes at once for a key.

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread;
use std::time::{Duration, Instant};

use crossterm::event::{self, KeyEvent, KeyEventKind};
use ratatui::Frame;

use crate::app::action::Action;

/// What the event loop needs of a view.
pub trait Screen {
    /// The action a key asks for, if any.
    fn action_for(&self, key: KeyEvent) -> Option<Action>;
    fn update(&mut self, action: Action);
    fn draw(&self, frame: &mut Frame);
    fn should_quit(&self) -> bool;
    /// Whether time matters now (playback running): ticks come faster then.
    fn animating(&self) -> bool;
}

/// Everything the loop wakes for.
#[derive(Debug)]
pub enum Event {
    Key(KeyEvent),
    /// The terminal changed size (the next frame is drawn at the new size).
    Resize,
    /// Reading the terminal failed; the loop ends with this error.
    InputFailed(io::Error),
}

/// How often the loop wakes while animating, and while idle.
const ANIMATING_POLL: Duration = Duration::from_millis(40);
const IDLE_POLL: Duration = Duration::from_millis(250);
/// How long the input thread waits for the terminal before checking it should stop.
const INPUT_POLL: Duration = Duration::from_millis(100);

/// Runs `screen` until it quits or a termination signal arrives.
pub fn run(screen: &mut dyn Screen) -> io::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in
        [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP]
    {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    let mut terminal = ratatui::try_init()?;
    let (sender, events) = mpsc::channel();
    let input = spawn_input(sender, Arc::clone(&stop));
    let outcome = event_loop(&mut terminal, screen, &events, &stop);
    stop.store(true, Ordering::Relaxed);
    // The reader sees the flag within one poll; a reader that failed has ended already.
    let _ = input.join();
    ratatui::try_restore()?;
    outcome
}

/// Reads the terminal on its own thread until `stop` is set, the loop has gone, or a
/// read fails (sent once, so a dead terminal cannot spin the loop).
fn spawn_input(sender: Sender<Event>, stop: Arc<AtomicBool>) -> thread::JoinHandle<()> {
    thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            let event = match event::poll(INPUT_POLL) {
                Ok(false) => continue,
                Ok(true) => match event::read() {
                    Ok(event::Event::Key(key)) if key.kind != KeyEventKind::Release => {
                        Event::Key(key)
                    }
                    Ok(event::Event::Resize(..)) => Event::Resize,
                    Ok(_) => continue,
                    Err(error) => Event::InputFailed(error),
                },
                Err(error) => Event::InputFailed(error),
            };
            let failed = matches!(event, Event::InputFailed(_));
            if sender.send(event).is_err() || failed {
                return;
            }
        }
    })
}

fn event_loop(
    terminal: &mut ratatui::DefaultTerminal,
    screen: &mut dyn Screen,
    events: &Receiver<Event>,
    stop: &AtomicBool,
) -> io::Result<()> {
    let mut last_tick = Instant::now();
    while !screen.should_quit() && !stop.load(Ordering::Relaxed) {
        terminal.draw(|frame| screen.draw(frame))?;
        let timeout = if screen.animating() { ANIMATING_POLL } else { IDLE_POLL };
        match events.recv_timeout(timeout) {
            Ok(Event::Key(key)) => {
                if let Some(action) = screen.action_for(key) {
                    screen.update(action);
                }
            }
            Ok(Event::Resize) | Err(RecvTimeoutError::Timeout) => {}
            Ok(Event::InputFailed(error)) => return Err(error),
            Err(RecvTimeoutError::Disconnected) => {
                return Err(io::Error::other("the terminal input reader stopped"));
            }
        }
        let now = Instant::now();
        screen.update(Action::Tick(now - last_tick));
        last_tick = now;
    }
    Ok(())
}
