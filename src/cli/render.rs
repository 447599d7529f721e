//! `empathic render`: one frame of a view as text, for bug reports and tests.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::args::{PRINTED_FRAME_SIZE, ThemeArgs, parse_size};
use super::console::print_stdout;
use crate::app::action::Action;
use crate::app::annotate::AnnotateState;
use crate::app::evaluate::Stage as EvaluateStage;
use crate::app::jobs::evaluation::{RobotSessions, run_evaluation};
use crate::app::proxy::ProxyTest;
use crate::app::shell::App;
use crate::app::train::TrainState;
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::view::View as _;
use crate::app::view_id::ViewId;
use crate::experiments::Masking;
use crate::mapping::run::{CURVES_FILE, FinishedRun};
use crate::reactions::features::Stride;
use crate::session::Session;
use crate::session::format::Task;
use crate::ui::shell::AppView;

/// Arguments of `empathic render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub(super) theme: ThemeArgs,
    /// The view: observe, replay, sorting, practice, train, evaluate or live (as they
    /// open, before a run), proxy (the masked replay, colours from seed 0, asking for the
    /// proxy id), or annotate (a session's reaction stream and its marks).
    #[arg(long, value_name = "VIEW", value_parser = parse_view)]
    view: ViewId,
    /// A folder to show (observe: a Robotaxi session; replay: any session; sorting: a
    /// robot sorting session; annotate: any session with reactions; train: a finished
    /// `train` run; evaluate: a finished run, evaluated here as the view's Enter does,
    /// H3's SIMULATED robot cohort written once into --out) [default: what the
    /// application opens with].
    #[arg(long, value_name = "DIR")]
    session: Option<PathBuf>,
    /// With --view evaluate --session: the folder H3's SIMULATED robot cohort is written
    /// into (once; reused when it is there).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The sessions the run given to evaluate was trained on [default: the bundled ones].
    #[arg(long, value_name = "DIR")]
    sessions: Vec<PathBuf>,
    /// The moment shown: a step (`12`) or seconds (`7.5s`; annotate: seconds on the
    /// reaction clock; train: the epoch after which the run is shown) [default: the
    /// start; train: the end].
    #[arg(long, value_name = "STEP|SECONDSs", value_parser = parse_moment)]
    at: Option<Moment>,
    /// Size of the printed frame.
    #[arg(long, value_name = "WxH", default_value = PRINTED_FRAME_SIZE, value_parser = parse_size)]
    size: (u16, u16),
}

/// A moment of a playback.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Moment {
    Step(usize),
    Seconds(f64),
}

impl std::fmt::Display for Moment {
    /// As it is given: `12` or `7.5s`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Step(step) => write!(f, "{step}"),
            Self::Seconds(seconds) => write!(f, "{seconds}s"),
        }
    }
}

fn parse_view(text: &str) -> Result<ViewId, String> {
    ViewId::ALL.into_iter().find(|v| v.slug() == text).ok_or_else(|| {
        let known: Vec<&str> = ViewId::ALL.iter().map(|v| v.slug()).collect();
        format!("{text:?} is not a view; views: {}", known.join(", "))
    })
}

fn parse_moment(text: &str) -> Result<Moment, String> {
    let bad = || format!("{text:?} is neither a step (12) nor seconds (7.5s)");
    match text.strip_suffix('s') {
        Some(seconds) => seconds
            .parse::<f64>()
            .ok()
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(Moment::Seconds)
            .ok_or_else(bad),
        None => text.parse().map(Moment::Step).map_err(|_| bad()),
    }
}

/// Prints the frame.
pub fn run(args: &RenderArgs) -> Result<ExitCode> {
    let theme = args.theme.load()?;
    let mut app = super::app::start()?;
    if !args.sessions.is_empty() && args.view != ViewId::Evaluate {
        bail!("--sessions: only the Evaluate view evaluates a run on sessions");
    }
    if args.out.is_some() && args.view != ViewId::Evaluate {
        bail!("--out: only the Evaluate view writes anything (H3's SIMULATED robot cohort)");
    }
    match args.view {
        ViewId::Train => show_training(&mut app, args)?,
        ViewId::Evaluate => show_evaluation(&mut app, args)?,
        view => {
            if let Some(dir) = &args.session {
                load_session(&mut app, view, dir)?;
            }
            if let Some(moment) = args.at {
                seek(&mut app, view, moment)?;
            }
        }
    }
    app.update(Action::ShowView(args.view));
    let (width, height) = args.size;
    let text = crate::ui::render_to_text(AppView { app: &app, theme: &theme }, width, height);
    print_stdout("frame", |out| out.write_all(text.as_bytes()))
}

fn load_session(app: &mut App, view: ViewId, dir: &std::path::Path) -> Result<()> {
    let session =
        Session::open(dir).with_context(|| format!("opening the session {}", dir.display()))?;
    let name = session.meta.id.clone();
    match (view, session.meta.task) {
        (ViewId::Observe, Task::Robotaxi) => {
            let (robot, table) = super::app::first_trajectory()?;
            app.views.observe = super::app::observe(dir, robot, table)?;
        }
        (ViewId::Proxy, Task::Robotaxi) => {
            app.views.proxy =
                ProxyTest::new(&session, Masking::seeded(0), None, false, Stride::DEFAULT)?;
        }
        (ViewId::Annotate, _) => {
            if session.frame_count() == 0 {
                bail!("--session {}: the session recorded no reactions", dir.display());
            }
            app.views.annotate = AnnotateState::new(&session, false, Stride::DEFAULT)?;
        }
        (ViewId::Replay, _) => {
            app.views.replay = super::app::replay(dir)?;
        }
        (ViewId::Sorting, Task::Sorting) => {
            let shown = session.sorting.context("the sorting session shows no trajectory")?;
            app.views.sorting = TrajectoryPlayback::new(name, shown.trajectory, shown.table);
        }
        (ViewId::Practice, _) => bail!("--session: the practice view drives a new episode"),
        (ViewId::Live, _) => bail!("--session: the Live view records a new session"),
        (view, task) => {
            bail!("--session {}: a {task:?} session has no {} view", dir.display(), view.slug())
        }
    }
    Ok(())
}

fn seek(app: &mut App, view: ViewId, moment: Moment) -> Result<()> {
    let views = &mut app.views;
    match (view, moment) {
        (ViewId::Observe, Moment::Seconds(s)) => views.observe.seek_time(s),
        (ViewId::Observe, Moment::Step(step)) => {
            let time = views
                .observe
                .step_time(step)
                .with_context(|| format!("--at {step}: the session has no step {step}"))?;
            views.observe.seek_time(time);
        }
        (ViewId::Replay, Moment::Step(step)) => {
            let (_, last) = views.replay.position();
            if step > last {
                bail!("--at {step} is past the replay's last index {last}");
            }
            views.replay.seek(step);
        }
        (ViewId::Replay, Moment::Seconds(s)) => views.replay.seek_time(s),
        (ViewId::Sorting, Moment::Seconds(s)) => views.sorting.seek_time(s),
        (ViewId::Annotate, Moment::Seconds(s)) => views.annotate.seek_time(s),
        (ViewId::Annotate, Moment::Step(step)) => bail!(
            "--at {step}: the Annotate view has no steps; give reaction-clock seconds ({step}s)"
        ),
        (view, moment) => bail!("--at {moment} does not apply to the {} view", view.slug()),
    }
    Ok(())
}

/// The Train view on the finished run `--session`, at its end or after epoch `--at`.
fn show_training(app: &mut App, args: &RenderArgs) -> Result<()> {
    let Some(dir) = &args.session else {
        if args.at.is_some() {
            bail!("--at: give the finished run to show with --session RUN");
        }
        return Ok(());
    };
    let run = FinishedRun::read(dir).with_context(|| format!("--session {}", dir.display()))?;
    let after = match args.at {
        None => None,
        Some(Moment::Step(epoch)) => {
            let last = run.curves.iter().map(|row| row.losses.epoch).max().unwrap_or_default();
            if epoch > last {
                bail!(
                    "--at {epoch}: the run's models trained {last} epochs at most ({})",
                    dir.join(CURVES_FILE).display()
                );
            }
            Some(epoch)
        }
        Some(Moment::Seconds(s)) => {
            bail!("--at {s}s: the Train view is shown after an epoch (--at 12), not at a time")
        }
    };
    let train = &app.views.train;
    let (plan, trials) = (train.plan().clone(), train.search_trials());
    app.views.train = TrainState::of_finished(plan, trials, dir, &run, after);
    Ok(())
}

/// The Evaluate view on the run `--session` evaluated on `--sessions`, computed here by
/// the view's own worker; an evaluation is one result, so it has no moment.
fn show_evaluation(app: &mut App, args: &RenderArgs) -> Result<()> {
    if let Some(moment) = args.at {
        bail!("--at {moment}: the Evaluate view shows a whole evaluation, not a moment of one");
    }
    let Some(dir) = &args.session else {
        if !args.sessions.is_empty() {
            bail!("--sessions: give the run to evaluate with --session RUN");
        }
        return Ok(());
    };
    let Some(out) = &args.out else {
        bail!(
            "--view evaluate --session {} writes H3's SIMULATED robot cohort: give the folder \
             for it with --out DIR (written once, reused when it is there)",
            dir.display()
        );
    };
    let evaluate = &mut app.views.evaluate;
    let sessions =
        if args.sessions.is_empty() { &evaluate.plan().sessions } else { &args.sessions };
    let mut plan = evaluate.plan().of_run(dir, sessions);
    if let RobotSessions::Simulated { dir, .. } = &mut plan.robot {
        dir.clone_from(out);
    }
    let (sender, messages) = std::sync::mpsc::channel();
    let send = move |message| {
        // The receiver lives until every message is taken in below.
        let _ = sender.send(message);
    };
    run_evaluation(&plan, &send, &AtomicBool::new(false));
    evaluate.begin(plan);
    evaluate.take_effects();
    for message in messages.try_iter() {
        evaluate.receive(message);
    }
    if let EvaluateStage::Failed(error) = evaluate.stage() {
        bail!("--session {}: {error}", dir.display());
    }
    Ok(())
}
