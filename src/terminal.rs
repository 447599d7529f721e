//! Running a view in the terminal: raw mode and the alternate screen, restored on
//! exit, on panic (ratatui's hook) and on SIGINT, SIGTERM and SIGHUP (a dropped SSH
//! connection); the clock is read here and handed to state as ticks.

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crossterm::event::{self, Event, KeyEvent, KeyEventKind};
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

/// How often the loop wakes while animating, and while idle.
const ANIMATING_POLL: Duration = Duration::from_millis(40);
const IDLE_POLL: Duration = Duration::from_millis(250);

/// Runs `screen` until it quits or a termination signal arrives.
pub fn run(screen: &mut dyn Screen) -> io::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in
        [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP]
    {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    let mut terminal = ratatui::try_init()?;
    let outcome = event_loop(&mut terminal, screen, &stop);
    ratatui::try_restore()?;
    outcome
}

fn event_loop(
    terminal: &mut ratatui::DefaultTerminal,
    screen: &mut dyn Screen,
    stop: &AtomicBool,
) -> io::Result<()> {
    let mut last_tick = Instant::now();
    while !screen.should_quit() && !stop.load(Ordering::Relaxed) {
        terminal.draw(|frame| screen.draw(frame))?;
        let timeout = if screen.animating() { ANIMATING_POLL } else { IDLE_POLL };
        if event::poll(timeout)? {
            if let Event::Key(key) = event::read()? {
                if key.kind != KeyEventKind::Release {
                    if let Some(action) = screen.action_for(key) {
                        screen.update(action);
                    }
                }
            }
        }
        let now = Instant::now();
        screen.update(Action::Tick(now - last_tick));
        last_tick = now;
    }
    Ok(())
}
