//! The application's frame: the tab bar, the view on screen, the hint line, and the
//! help overlay or the "terminal too small" notice, drawn once for every view (a locked
//! application's tab bar names its one view).

use std::ops::Range;

use crossterm::event::{MouseButton, MouseEvent, MouseEventKind};
use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use super::annotate::{self, AnnotateView};
use super::evaluate::{self, EvaluateView};
use super::live::{self, LiveShown, LiveView};
use super::observe::{self, ObserveView};
use super::practice::{self, PracticeShown, PracticeView};
use super::proxy::{self, ProxyView};
use super::record::{self, RecordView};
use super::replay::{self, ReplayView};
use super::study::{self, StudyView};
use super::theme::Theme;
use super::train::{self, TrainView};
use super::trajectory::{self, TrajectoryView};
use super::{HelpOverlay, HintLine, TooSmall};
use crate::app::action::Action;
use crate::app::shell::{App, LockedView, Shown, Views};
use crate::app::view::Records;
use crate::app::view_id::ViewId;

/// Rows the shell takes from every view: the tab bar and the hint line.
const CHROME_ROWS: u16 = 2;

/// The smallest terminal a view is drawn in (smaller shows the notice).
pub fn min_size(view: ViewId) -> (u16, u16) {
    let (width, height) = match view {
        ViewId::Observe => observe::MIN_SIZE,
        ViewId::Replay => replay::MIN_SIZE,
        ViewId::Proxy => proxy::MIN_SIZE,
        ViewId::Practice => practice::MIN_SIZE,
        ViewId::Sorting => trajectory::MIN_SIZE,
        ViewId::Train => train::MIN_SIZE,
        ViewId::Evaluate => evaluate::MIN_SIZE,
        ViewId::Annotate => annotate::MIN_SIZE,
        ViewId::Live => live::MIN_SIZE,
    };
    (width, height + CHROME_ROWS)
}

/// The tabs of an application and the columns each takes.
type Tabs = (Line<'static>, Vec<(ViewId, Range<u16>)>);

/// How an application's frame draws what it shows: its nine views, or the one view it is
/// locked on.
pub trait Drawn: Shown + Sized {
    /// The smallest terminal the application is drawn in now.
    fn needed(app: &App<Self>) -> (u16, u16);
    /// The tab bar, and the columns each tab takes.
    fn tabs(app: &App<Self>, theme: &Theme, width: u16) -> Tabs;
    /// The view on screen.
    fn draw(app: &App<Self>, theme: &Theme, area: Rect, buf: &mut Buffer);
}

impl Drawn for Views {
    fn needed(app: &App) -> (u16, u16) {
        min_size(app.active())
    }

    fn tabs(app: &App, theme: &Theme, width: u16) -> Tabs {
        tabs(app, theme, width)
    }

    fn draw(app: &App, theme: &Theme, area: Rect, buf: &mut Buffer) {
        draw_view(app, theme, area, buf);
    }
}

/// A locked application's one view is named alone, with no tab to click.
impl Drawn for LockedView {
    fn needed(app: &App<Self>) -> (u16, u16) {
        let (width, height) = match &app.views {
            LockedView::Study(_) => study::MIN_SIZE,
            LockedView::Record(_) => record::MIN_SIZE,
        };
        (width, height + CHROME_ROWS)
    }

    fn tabs(app: &App<Self>, theme: &Theme, _: u16) -> Tabs {
        let tab = Span::styled(format!(" {} ", app.title()), theme.highlight);
        (Line::from(vec![Span::raw(" "), tab]), Vec::new())
    }

    fn draw(app: &App<Self>, theme: &Theme, area: Rect, buf: &mut Buffer) {
        match &app.views {
            LockedView::Study(state) => StudyView { state, theme }.render(area, buf),
            LockedView::Record(run) => {
                RecordView { snapshot: run.live().snapshot(), theme }.render(area, buf);
            }
        }
    }
}

/// The tab bar: every view's digit and title, and the columns each tab takes; when they
/// do not all fit, the other views show their digit only, so the view on screen is
/// always named. A session recording behind the view on screen is said at its right
/// end (`● REC Live`, `❚❚` when its episode waits), named while there is room.
fn tabs(app: &App, theme: &Theme, width: u16) -> Tabs {
    let recording = app.recording_elsewhere();
    let note = |named: bool| {
        let mut spans = Vec::new();
        for &(view, records) in &recording {
            spans.push(Span::styled(" ● REC", theme.negative));
            if named {
                spans.push(Span::styled(format!(" {}", view.title()), theme.text));
            }
            if records == Records::Paused {
                spans.push(Span::styled(" ❚❚", theme.text));
            }
        }
        spans.push(Span::raw(" "));
        Line::from(spans)
    };
    if recording.is_empty() {
        return view_tabs(app, theme, width);
    }
    // The tabs leave room for the short note at least.
    let short = u16::try_from(note(false).width()).unwrap_or(u16::MAX);
    let (mut line, places) = view_tabs(app, theme, width.saturating_sub(short));
    let room = usize::from(width).saturating_sub(line.width());
    if let Some(note) = [note(true), note(false)].into_iter().find(|note| note.width() <= room) {
        line.spans.push(Span::raw(" ".repeat(room - note.width())));
        line.spans.extend(note.spans);
    }
    (line, places)
}

/// The tab bar's tabs alone (see [`tabs`]).
fn view_tabs(app: &App, theme: &Theme, width: u16) -> Tabs {
    let build = |all_named: bool| {
        let mut spans = vec![Span::raw(" ")];
        let mut places = Vec::new();
        let mut column: u16 = 1;
        for (digit, view) in (1..).zip(ViewId::ALL) {
            let active = view == app.active();
            let style = if active { theme.highlight } else { theme.dim };
            let text = if active || all_named {
                format!(" {digit} {} ", view.title())
            } else {
                format!(" {digit} ")
            };
            let end = column.saturating_add(text.chars().count() as u16);
            places.push((view, column..end));
            column = end.saturating_add(1);
            spans.push(Span::styled(text, style));
            spans.push(Span::raw(" "));
        }
        (Line::from(spans), places)
    };
    let named = build(true);
    if named.0.width() <= usize::from(width) { named } else { build(false) }
}

/// What a mouse event on the application drawn in `area` asks for: a left click on a
/// tab shows its view, the wheel steps the cursor (nothing while the view does not fit).
pub fn mouse_action<S: Drawn>(
    app: &App<S>,
    theme: &Theme,
    mouse: MouseEvent,
    area: Rect,
) -> Option<Action> {
    let needed = S::needed(app);
    if area.width < needed.0 || area.height < needed.1 {
        return None;
    }
    match mouse.kind {
        MouseEventKind::Down(MouseButton::Left) if mouse.row == area.y => {
            let (_, places) = S::tabs(app, theme, area.width);
            let column = mouse.column.saturating_sub(area.x);
            places
                .into_iter()
                .find(|(_, span)| span.contains(&column))
                .map(|(v, _)| Action::ShowView(v))
        }
        MouseEventKind::ScrollDown => Some(Action::StepForward),
        MouseEventKind::ScrollUp => Some(Action::StepBack),
        _ => None,
    }
}

/// The application drawn from its state.
///
/// ```text
///  1 Observe  2 Replay  3 Robot sorting  4 Practice  <- tab bar, the view on screen marked
/// ┌─────────────────────────────────────────────┐
/// │ the view on screen (its panels only)        │
/// └─────────────────────────────────────────────┘
///  space play/pause  → step  ...  ? help  q quit   <- hint line, disabled keys dimmed
/// ```
pub struct AppView<'a, S = Views> {
    pub app: &'a App<S>,
    pub theme: &'a Theme,
}

impl<S: Drawn> Widget for AppView<'_, S> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let needed = S::needed(self.app);
        if area.width < needed.0 || area.height < needed.1 {
            TooSmall { needed, theme: self.theme }.render(area, buf);
            return;
        }
        let [tabs, body, hints] =
            Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)])
                .areas(area);
        let (line, _) = S::tabs(self.app, self.theme, tabs.width);
        Paragraph::new(line).render(tabs, buf);
        S::draw(self.app, self.theme, body, buf);
        let keys = self.app.view_keys();
        HintLine { table: &keys, theme: self.theme }.render(hints, buf);
        if self.app.help_shown() {
            let title = match self.app.focused_panel() {
                Some(panel) => format!("{} keys · {panel} focused", self.app.title()),
                None => format!("{} keys", self.app.title()),
            };
            HelpOverlay { title: &title, table: &keys, theme: self.theme }.render(body, buf);
        }
    }
}

/// The view on screen of the application's nine.
fn draw_view(app: &App, theme: &Theme, area: Rect, buf: &mut Buffer) {
    let view = app.active();
    let views = &app.views;
    let focus = app.focus(view);
    match view {
        ViewId::Observe => {
            let snapshot = views.observe.snapshot();
            ObserveView { snapshot, focus, theme }.render(area, buf);
        }
        ViewId::Proxy => ProxyView { state: &views.proxy, focus, theme }.render(area, buf),
        ViewId::Replay => {
            ReplayView { snapshot: views.replay.snapshot(), focus, theme }.render(area, buf);
        }
        ViewId::Practice => {
            let shown = PracticeShown::of(&views.practice);
            PracticeView { shown, focus, theme }.render(area, buf);
        }
        ViewId::Sorting => {
            let playback = TrajectoryView::playback(&views.sorting, theme);
            TrajectoryView { focus: Some(focus), ..playback }.render(area, buf);
        }
        ViewId::Train => TrainView { state: &views.train, focus, theme }.render(area, buf),
        ViewId::Evaluate => {
            EvaluateView { state: &views.evaluate, focus, theme }.render(area, buf);
        }
        ViewId::Annotate => {
            let snapshot = views.annotate.snapshot();
            AnnotateView { snapshot, focus, theme }.render(area, buf);
        }
        ViewId::Live => {
            LiveView { shown: LiveShown::of(&views.live), focus, theme }.render(area, buf);
        }
    }
}
