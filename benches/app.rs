//! The application's drawing: a full Observe frame at 160x48, start to first frame (the
//! bundled session read, the mapping run over it, the belief built, one frame drawn),
//! and the bytes a replay at normal speed writes to the terminal per second.

use std::cell::Cell;
use std::hint::black_box;
use std::io::Write;
use std::rc::Rc;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use empathic::app::action::Action;
use empathic::app::shell::App;
use empathic::app::view_id::ViewId;
use empathic::ui::shell::AppView;
use empathic::ui::theme::{ColorMode, Theme};
use ratatui::backend::{CrosstermBackend, TestBackend};
use ratatui::layout::Rect;
use ratatui::{Terminal, TerminalOptions, Viewport};

/// How often the event loop redraws while a playback runs (`terminal.rs`).
const FRAME_PERIOD: Duration = Duration::from_millis(40);
const SECONDS_PLAYED: u32 = 30;

/// A terminal that counts what it is sent.
struct Counting(Rc<Cell<usize>>);

impl Write for Counting {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.0.set(self.0.get() + bytes.len());
        Ok(bytes.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn bundled_app() -> App {
    empathic::cli::app::start().expect("the bundled session and checkpoint open")
}

fn draw(terminal: &mut Terminal<TestBackend>, app: &App, theme: &Theme) {
    terminal
        .draw(|frame| frame.render_widget(AppView { app, theme }, frame.area()))
        .expect("a test terminal draws");
}

fn frames(c: &mut Criterion) {
    let theme = Theme::load(None, ColorMode::TrueColor).expect("the default theme loads");
    let mut app = bundled_app();
    app.views.observe.seek_time(20.0);
    let mut terminal = Terminal::new(TestBackend::new(160, 48)).expect("a test terminal");
    c.bench_function("observe frame 160x48", |b| {
        b.iter(|| {
            // A fresh buffer each time, so the whole frame is drawn and diffed.
            terminal.clear().expect("a test terminal clears");
            draw(&mut terminal, black_box(&app), &theme);
        });
    });
    c.bench_function("start to first frame 160x48", |b| {
        b.iter(|| {
            let app = bundled_app();
            let mut terminal = Terminal::new(TestBackend::new(160, 48)).expect("a test terminal");
            draw(&mut terminal, &app, &theme);
        });
    });
}

/// Plays the bundled session at normal speed for 30 s, drawing every 40 ms into a
/// terminal backend that counts the bytes it would send, and prints bytes per second.
fn bytes_per_second(c: &mut Criterion) {
    let theme = Theme::load(None, ColorMode::TrueColor).expect("the default theme loads");
    let written = |view: ViewId| -> usize {
        let mut app = bundled_app();
        app.update(Action::ShowView(view));
        app.update(Action::TogglePlay);
        let options = TerminalOptions { viewport: Viewport::Fixed(Rect::new(0, 0, 160, 48)) };
        let count = Rc::new(Cell::new(0));
        let backend = CrosstermBackend::new(Counting(Rc::clone(&count)));
        let mut terminal =
            Terminal::with_options(backend, options).expect("a fixed viewport needs no terminal");
        let frames = SECONDS_PLAYED * (1000 / FRAME_PERIOD.as_millis() as u32);
        for _ in 0..frames {
            terminal
                .draw(|frame| {
                    frame.render_widget(AppView { app: &app, theme: &theme }, frame.area());
                })
                .expect("counted drawing cannot fail");
            app.update(Action::Tick(FRAME_PERIOD));
        }
        count.get()
    };
    for view in [ViewId::Observe, ViewId::Replay] {
        let bytes = written(view);
        eprintln!(
            "{}: {} bytes per second of playback at normal speed (160x48, {} s)",
            view.title(),
            bytes / SECONDS_PLAYED as usize,
            SECONDS_PLAYED
        );
    }
    c.bench_function("one second of observe playback 160x48", |b| {
        let mut app = bundled_app();
        app.update(Action::TogglePlay);
        let mut terminal = Terminal::new(TestBackend::new(160, 48)).expect("a test terminal");
        b.iter(|| {
            for _ in 0..25 {
                draw(&mut terminal, &app, &theme);
                app.update(Action::Tick(FRAME_PERIOD));
            }
            if !app.animating() {
                app.update(Action::First);
                app.update(Action::TogglePlay);
            }
        });
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(4));
    targets = frames, bytes_per_second
}
criterion_main!(benches);
