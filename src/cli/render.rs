//! `empathic render`: one frame of a view as text, for bug reports and tests.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::ThemeArgs;
use super::robotaxi::parse_size;
use crate::app::action::Action;
use crate::app::annotate::AnnotateState;
use crate::app::proxy::ProxyTest;
use crate::app::shell::App;
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::view::ViewId;
use crate::experiments::Masking;
use crate::reactions::features::Stride;
use crate::session::Session;
use crate::session::format::Task;
use crate::ui::shell::AppView;

/// Arguments of `empathic render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The view: observe, replay, sorting, practice, train, evaluate or live (as they
    /// open, before a run), proxy (the masked replay, colours from seed 0, asking for the
    /// proxy id), or annotate (a session's reaction stream and its marks).
    #[arg(long, value_name = "VIEW", value_parser = parse_view)]
    view: ViewId,
    /// A session folder to show (observe: a Robotaxi session; replay: any session;
    /// sorting: a robot sorting session; annotate: any session with reactions)
    /// [default: what the application opens with].
    #[arg(long, value_name = "DIR")]
    session: Option<PathBuf>,
    /// The moment shown: a step (`12`) or seconds (`7.5s`; annotate: seconds on the
    /// reaction clock) [default: the start].
    #[arg(long, value_name = "STEP|SECONDSs", value_parser = parse_moment)]
    at: Option<Moment>,
    /// Size of the frame.
    #[arg(long, value_name = "WxH", default_value = "160x48", value_parser = parse_size)]
    size: (u16, u16),
}

/// A moment of a playback.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Moment {
    Step(usize),
    Seconds(f64),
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
pub fn run(args: &RenderArgs, theme: &ThemeArgs) -> Result<ExitCode> {
    let theme = theme.load()?;
    let mut app = super::app::start()?;
    if let Some(dir) = &args.session {
        load_session(&mut app, args.view, dir)?;
    }
    if let Some(moment) = args.at {
        seek(&mut app, args.view, moment)?;
    }
    app.update(Action::ShowView(args.view));
    let (width, height) = args.size;
    let text = crate::ui::render_to_text(AppView { app: &app, theme: &theme }, width, height);
    super::print_stdout("frame", |out| out.write_all(text.as_bytes()))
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
                ProxyTest::new(&session, Masking::seeded(0), None, false, Stride::DEFAULT);
        }
        (ViewId::Annotate, _) => {
            if session.frame_count() == 0 {
                bail!("--session {}: the session recorded no reactions", dir.display());
            }
            app.views.annotate = AnnotateState::new(&session, false, Stride::DEFAULT);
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
        (ViewId::Evaluate, _) => {
            bail!("--session: the Evaluate view evaluates a train run (Enter in the application)")
        }
        (ViewId::Train, _) => bail!(
            "--session: the Train view trains on sessions folders (empathic train --view \
             --sessions DIR --out RUN)"
        ),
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
        (view, moment) => bail!("--at {moment:?} does not apply to the {} view", view.slug()),
    }
    Ok(())
}
