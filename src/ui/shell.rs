//! The application's frame: the tab bar, the view on screen, the hint line, and the
//! help overlay or the "terminal too small" notice, drawn once for every view.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Widget};

use super::annotate::{self, AnnotateView};
use super::episode::{self, EpisodeView};
use super::evaluate::{self, EvaluateView};
use super::observe::{self, ObserveView};
use super::proxy::{self, ProxyView};
use super::replay::{self, ReplayView};
use super::theme::Theme;
use super::train::{self, TrainView};
use super::trajectory::{self, TrajectoryView};
use super::{HelpOverlay, HintLine, TooSmall};
use crate::app::shell::App;
use crate::app::view::ViewId;

/// Rows the shell takes from every view: the tab bar and the hint line.
const CHROME_ROWS: u16 = 2;

/// The smallest terminal a view is drawn in (smaller shows the notice).
pub fn min_size(view: ViewId) -> (u16, u16) {
    let (width, height) = match view {
        ViewId::Observe => observe::MIN_SIZE,
        ViewId::Replay => replay::MIN_SIZE,
        ViewId::Proxy => proxy::MIN_SIZE,
        ViewId::Practice => episode::MIN_SIZE,
        ViewId::Sorting => trajectory::MIN_SIZE,
        ViewId::Train => train::MIN_SIZE,
        ViewId::Evaluate => evaluate::MIN_SIZE,
        ViewId::Annotate => annotate::MIN_SIZE,
    };
    (width, height + CHROME_ROWS)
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
pub struct AppView<'a> {
    pub app: &'a App,
    pub theme: &'a Theme,
}

impl Widget for AppView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let active = self.app.active();
        let needed = min_size(active);
        if area.width < needed.0 || area.height < needed.1 {
            TooSmall { needed, theme: self.theme }.render(area, buf);
            return;
        }
        let [tabs, body, hints] =
            Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)])
                .areas(area);
        self.tab_bar(tabs, buf);
        self.view(active, body, buf);
        let mut keys = self.app.view(active).keys();
        keys.extend(crate::app::keymap::global());
        HintLine { table: &keys, theme: self.theme }.render(hints, buf);
        if self.app.help_shown() {
            let title = format!("{} keys", active.title());
            HelpOverlay { title: &title, table: &keys, theme: self.theme }.render(body, buf);
        }
    }
}

impl AppView<'_> {
    /// Every view's digit and title; when they do not all fit, the other views show
    /// their digit only, so the view on screen is always named.
    fn tab_bar(&self, area: Rect, buf: &mut Buffer) {
        let tabs = |all_named: bool| {
            let mut spans = vec![Span::raw(" ")];
            for (digit, view) in (1..).zip(ViewId::ALL) {
                let active = view == self.app.active();
                let style = if active { self.theme.highlight } else { self.theme.dim };
                let text = if active || all_named {
                    format!(" {digit} {} ", view.title())
                } else {
                    format!(" {digit} ")
                };
                spans.push(Span::styled(text, style));
                spans.push(Span::raw(" "));
            }
            Line::from(spans)
        };
        let named = tabs(true);
        let line = if named.width() <= usize::from(area.width) { named } else { tabs(false) };
        Paragraph::new(line).render(area, buf);
    }

    fn view(&self, view: ViewId, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let views = &self.app.views;
        match view {
            ViewId::Observe => {
                ObserveView { snapshot: views.observe.snapshot(), theme }.render(area, buf);
            }
            ViewId::Proxy => ProxyView { state: &views.proxy, theme }.render(area, buf),
            ViewId::Replay => {
                ReplayView { snapshot: views.replay.snapshot(), theme }.render(area, buf);
            }
            ViewId::Practice => EpisodeView::drive(&views.practice, theme).render(area, buf),
            ViewId::Sorting => TrajectoryView::playback(&views.sorting, theme).render(area, buf),
            ViewId::Train => TrainView { state: &views.train, theme }.render(area, buf),
            ViewId::Evaluate => EvaluateView { state: &views.evaluate, theme }.render(area, buf),
            ViewId::Annotate => {
                AnnotateView { snapshot: views.annotate.snapshot(), theme }.render(area, buf);
            }
        }
    }
}
