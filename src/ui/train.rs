//! The Train view: the loss curves of the model on screen (the kept epoch marked), the
//! run and its hyper-parameters, the random search's trials as they finish, and a
//! progress line.

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget, Wrap};

use super::focus::{draw_panels, mark_focus};
use super::series::{Series, TimeSeries};
use super::theme::Theme;
use crate::app::focus::Focus;
use crate::app::jobs::training::OutFolder;
use crate::app::train::{ModelCurves, Phase, TrainState};
use crate::mapping::config::HyperParams;
use crate::mapping::run::RunSettings;
use crate::mapping::train::EpochLosses;
use crate::report::counted;

/// The smallest area the view is drawn in.
pub const MIN_SIZE: (u16, u16) = (60, 14);
/// Width of the run panel beside the curves, from 120 columns on the wider one.
const RUN_WIDTH: (u16, u16) = (34, 52);
const WIDE_FROM: u16 = 120;
/// Most rows the trials table takes.
const TRIAL_ROWS: u16 = 12;

/// Draws the Train view.
///
/// ```text
/// ┌ Training loss · final 0 · 3/5 · kept 3 ────┐┌ Run ─────────────────┐
/// │ the training loss per epoch                ││ state, data, settings │
/// └────────────────────────────────────────────┘│                      │
/// ┌ Held-out loss · test, validation ──────────┐│                      │
/// │ on a scale of their own, the kept epoch    ││                      │
/// └────────────────────────────────────────────┘└──────────────────────┘
/// ┌ Trials (random search) ──────────────────────────────────────────────┐  (a search)
/// └─────────────────────────────────────────────────────────────────────┘
///  ████████······ 12/25 epochs · 2 of 5 models · training
/// ```
///
/// A zoomed panel takes all but the progress line; the trials, zoomed without a search,
/// say how to start one.
pub struct TrainView<'a> {
    pub state: &'a TrainState,
    pub focus: Focus,
    pub theme: &'a Theme,
}

impl Widget for TrainView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let searching = self.settings().search_trials.is_some();
        let trial_rows = if searching {
            (self.state.trials().len() as u16 + 3).clamp(4, TRIAL_ROWS).min(area.height / 3)
        } else {
            0
        };
        let [top, trials, progress] = Layout::vertical([
            Constraint::Min(0),
            Constraint::Length(trial_rows),
            Constraint::Length(1),
        ])
        .areas(area);
        let run_width = if area.width >= WIDE_FROM { RUN_WIDTH.1 } else { RUN_WIDTH.0 };
        let [curves, run] =
            Layout::horizontal([Constraint::Min(0), Constraint::Length(run_width)]).areas(top);
        let areas = [Some(curves), Some(run), Some(trials).filter(|_| searching)];
        draw_panels(
            Some(self.focus),
            &areas,
            top.union(trials),
            self.theme,
            buf,
            |panel, at, buf| match panel {
                0 => self.curves(at, buf),
                1 => self.run(at, buf),
                _ => self.trials(at, buf),
            },
        );
        self.progress(progress, buf);
    }
}

impl TrainView<'_> {
    /// The settings of the run on screen, or of the one Enter starts.
    fn settings(&self) -> &RunSettings {
        self.state.start().map_or(&self.state.plan().settings, |start| &start.settings)
    }

    fn curves(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let Some(model) = self.state.shown() else {
            let text = match self.state.phase() {
                Phase::Ready => "Enter trains a mapping; its losses are drawn here per epoch",
                _ => "waiting for the first epoch",
            };
            let block = Block::bordered()
                .border_style(theme.border)
                .title(Span::styled(" Loss ", theme.title));
            Paragraph::new(Span::styled(text, theme.dim))
                .wrap(Wrap { trim: true })
                .block(block)
                .render(area, buf);
            return;
        };
        let pick = |f: fn(&EpochLosses) -> Option<f64>| -> Vec<(f64, f64)> {
            model.curves.iter().filter_map(|l| Some((l.epoch as f64, f(l)?))).collect()
        };
        let train = pick(|l| l.train);
        let test = pick(|l| l.test);
        let validation = pick(|l| l.validation);
        let mut held_out = vec![Series { name: "test", points: &test, style: theme.plot_b }];
        if !validation.is_empty() {
            held_out.push(Series { name: "validation", points: &validation, style: theme.plot_c });
        }
        // The held-out losses get a plot and a scale of their own: under the training
        // loss's first epochs they would lie flat along the bottom.
        let [upper, lower] = Layout::vertical([Constraint::Fill(1); 2]).areas(area);
        let title = curves_title(model);
        let train = vec![Series { name: "train", points: &train, style: theme.plot_a }];
        let best = model.best_epoch();
        LossPlot { title: &title, series: train, best, max_epochs: model.max_epochs, theme }
            .render(upper, buf);
        let title = "Held-out loss";
        LossPlot { title, series: held_out, best, max_epochs: model.max_epochs, theme }
            .render(lower, buf);
        if self.focus.panel == 0 {
            mark_focus(upper, theme, buf);
            mark_focus(lower, theme, buf);
        }
    }

    fn run(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let state = self.state;
        // The results first: a small panel cuts its last lines.
        let mut lines = vec![self.phase_line()];
        lines.extend(self.result_lines());
        if let Some(start) = state.start() {
            let mut data = vec![Span::styled("data ", theme.dim)];
            // A cohort's own statement already opens with the word; say it once.
            if start.simulated && !start.data.starts_with("SIMULATED") {
                data.push(Span::styled("SIMULATED ", theme.simulated));
            }
            data.push(Span::styled(start.data.clone(), theme.text));
            lines.push(Line::from(data));
            lines.push(pair(
                "sessions",
                &format!(
                    "{} of {}",
                    start.sessions,
                    counted(start.participants, "participant", "participants")
                ),
                theme.value,
                theme,
            ));
            lines.push(pair("folder", &start.out.display().to_string(), theme.value, theme));
        } else {
            let plan = state.plan();
            let sessions: Vec<String> =
                plan.sessions.iter().map(|p| p.display().to_string()).collect();
            lines.push(pair("sessions", &sessions.join(", "), theme.value, theme));
            let out = match &plan.out {
                OutFolder::Given(dir) => dir.display().to_string(),
                OutFolder::FirstFreeIn(dir) => {
                    format!("{}/train-N (first free)", dir.display())
                }
            };
            lines.push(pair("folder", &out, theme.value, theme));
        }
        lines.push(pair("protocol", &protocol_text(self.settings()), theme.value, theme));
        let hyper_params = state.start().and_then(|start| start.hyper_params.as_ref());
        if let Some(hp) = hyper_params {
            lines.extend(hyper_param_lines(hp).into_iter().map(|text| {
                Line::from(vec![Span::styled("  ", theme.dim), Span::styled(text, theme.text)])
            }));
        } else if self.settings().search_trials.is_some() {
            lines.push(Line::from(Span::styled("  the search chooses the final set", theme.dim)));
        }
        for note in state.start().map_or(&[][..], |start| &start.notes[..]) {
            lines.push(Line::from(Span::styled(note.clone(), theme.dim)));
        }
        let block =
            Block::bordered().border_style(theme.border).title(Span::styled(" Run ", theme.title));
        Paragraph::new(lines).wrap(Wrap { trim: true }).block(block).render(area, buf);
    }

    /// Each final model's figures, and the summary's warnings.
    fn result_lines(&self) -> Vec<Line<'static>> {
        let theme = self.theme;
        let mut lines = Vec::new();
        let Some(summary) = self.state.summary() else { return lines };
        for model in &summary.final_models {
            let baseline =
                model.holdout_baseline.map_or_else(String::new, |b| format!(" (baseline {b:.4})"));
            let holdout = model.holdout.map_or_else(|| "-".to_owned(), |h| format!("{h:.4}"));
            lines.push(pair(
                &format!("final {}", model.repetition),
                &format!(
                    "kept epoch {}, test {:.4}, holdout {holdout}{baseline}",
                    model.best_epoch, model.test
                ),
                theme.positive,
                theme,
            ));
        }
        for warning in &summary.warnings {
            lines.push(Line::from(Span::styled(warning.clone(), theme.warning)));
        }
        lines
    }

    fn phase_line(&self) -> Line<'static> {
        let theme = self.theme;
        let (text, style) = match self.state.phase() {
            Phase::Ready => ("ready: Enter trains, r searches first".to_owned(), theme.text),
            Phase::Starting => ("reading the sessions".to_owned(), theme.text),
            Phase::Running { cancelling: false } => ("training".to_owned(), theme.value),
            Phase::Running { cancelling: true } => {
                ("cancelling at the next epoch".to_owned(), theme.warning)
            }
            Phase::Finished => ("finished".to_owned(), theme.positive),
            Phase::Cancelled => {
                ("cancelled: finished models are kept; Enter continues".to_owned(), theme.warning)
            }
            Phase::Failed(error) => (format!("failed: {error}"), theme.warning),
        };
        Line::from(Span::styled(text, style))
    }

    fn trials(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let trials = self.state.trials();
        let best = trials
            .iter()
            .min_by(|a, b| a.mean_validation.total_cmp(&b.mean_validation))
            .map(|trial| trial.trial);
        let mut lines = vec![Line::from(Span::styled(
            format!(
                "{:>5} {:>9}  {:<6} {:>7} {:>5} {:>7} {:>3} {:>3}  widths",
                "trial", "mean val", "window", "lr", "batch", "dropout", "λ1", "λ2"
            ),
            theme.dim,
        ))];
        let visible = usize::from(area.height.saturating_sub(3));
        for trial in trials.iter().rev().take(visible).rev() {
            let raw = trial.hyper_params.raw();
            let marked = Some(trial.trial) == best;
            let widths: Vec<String> = raw.widths.iter().map(ToString::to_string).collect();
            let text = format!(
                "{:>5} {:>9.4}  k{:<2}l{:<2} {:>7.5} {:>5} {:>7.3} {:>3} {:>3}  {}",
                trial.trial,
                trial.mean_validation,
                raw.window.before,
                raw.window.after,
                raw.learning_rate,
                raw.batch_size,
                raw.dropout,
                raw.lambda1,
                raw.lambda2,
                widths.join(",")
            );
            let style = if marked { theme.posterior_map } else { theme.text };
            let mut spans = vec![Span::styled(text, style)];
            if marked {
                spans.push(Span::styled(" ◀ best", theme.posterior_map));
            }
            lines.push(Line::from(spans));
        }
        let title = match self.settings().search_trials {
            Some(total) => format!(" Trials · {} of {total} done ", trials.len()),
            None => " Trials · no random search: r runs one ".to_owned(),
        };
        let block =
            Block::bordered().border_style(theme.border).title(Span::styled(title, theme.title));
        Paragraph::new(lines).block(block).render(area, buf);
    }

    fn progress(&self, area: Rect, buf: &mut Buffer) {
        let theme = self.theme;
        let Some((done, total)) = self.state.progress() else {
            return;
        };
        let width = usize::from(area.width / 4);
        let filled = (done * width).checked_div(total).unwrap_or(0);
        let finished = self.state.models_done();
        let planned = self.state.start().map_or(0, |start| start.models);
        Paragraph::new(Line::from(vec![
            Span::raw(" "),
            Span::styled("█".repeat(filled), theme.plot_a),
            Span::styled("·".repeat(width - filled), theme.dim),
            Span::styled(
                format!(" {done}/{total} epochs · {finished} of {planned} models done"),
                theme.text,
            ),
        ]))
        .render(area, buf);
    }
}

/// Loss curves over the epochs, on a scale from their lowest to their highest value,
/// the kept epoch marked.
struct LossPlot<'a> {
    title: &'a str,
    series: Vec<Series<'a>>,
    best: Option<usize>,
    max_epochs: usize,
    theme: &'a Theme,
}

impl Widget for LossPlot<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let values = self.series.iter().flat_map(|s| s.points.iter().map(|p| p.1));
        let (low, high) = values
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), v| (low.min(v), high.max(v)));
        let (low, high) = if low <= high { (low, high) } else { (0.0, 1.0) };
        let pad = ((high - low) * 0.1).max(0.05);
        let y_bounds = [(low - pad).max(0.0), high + pad];
        let marker: Vec<(f64, f64)> = self.best.map_or_else(Vec::new, |epoch| {
            vec![(epoch as f64, y_bounds[0]), (epoch as f64, y_bounds[1])]
        });
        let marker_name = self.best.map_or_else(String::new, |epoch| format!("kept {epoch}"));
        let mut series = self.series;
        if !marker.is_empty() {
            series.push(Series {
                name: &marker_name,
                points: &marker,
                style: self.theme.posterior_map,
            });
        }
        TimeSeries {
            title: self.title,
            notes: Vec::new(),
            series,
            x_bounds: [0.0, self.max_epochs.max(1) as f64],
            y_bounds,
            theme: self.theme,
        }
        .render(area, buf);
    }
}

fn curves_title(model: &ModelCurves) -> String {
    let epoch = model.curves.last().map_or(0, |losses| losses.epoch);
    let state = if model.kept.is_some() { " done" } else { "" };
    format!("Training loss · {} · {epoch}/{}{state}", model.name(), model.max_epochs)
}

fn protocol_text(settings: &RunSettings) -> String {
    let search = settings
        .search_trials
        .map_or_else(|| "the paper's set".to_owned(), |n| format!("search {n} sets"));
    let patience =
        settings.patience.map_or_else(|| "no early stop".to_owned(), |p| format!("patience {p}"));
    format!(
        "{search}, {} epochs, {}, seed {}, {patience}",
        settings.max_epochs,
        counted(settings.repetitions, "final model", "final models"),
        settings.seed
    )
}

fn hyper_param_lines(hp: &HyperParams) -> Vec<String> {
    let raw = hp.raw();
    let widths: Vec<String> = raw.widths.iter().map(ToString::to_string).collect();
    vec![
        format!(
            "window k {} l {} · lr {} · batch {}",
            raw.window.before, raw.window.after, raw.learning_rate, raw.batch_size
        ),
        format!("dropout {:.4} · λ1 {} · λ2 {}", raw.dropout, raw.lambda1, raw.lambda2),
        format!("widths {} · {}", widths.join(","), hp.ablation()),
    ]
}

fn pair(name: &str, value: &str, style: ratatui::style::Style, theme: &Theme) -> Line<'static> {
    Line::from(vec![
        Span::styled(format!("{name} "), theme.dim),
        Span::styled(value.to_owned(), style),
    ])
}
