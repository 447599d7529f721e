//! The application in the terminal: every view's starting state, one screen for all.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use crossterm::event::{KeyEvent, MouseEvent};
use ratatui::Frame;
use ratatui::layout::Rect;

use super::args::ViewArgs;
use super::console::require_terminal;
use super::lsl::{LslArgs, LslOpenFaceArgs};
use super::openface::OpenFaceArgs;
use super::recording::{finish_live_on_exit, finish_practice_on_exit};
use super::setup::{app_live_setup, app_practice_setup};
use crate::app::action::Action;
use crate::app::annotate::AnnotateState;
use crate::app::evaluate::{self, EvaluateState};
use crate::app::jobs::evaluation::{self, EvaluatePlan, RobotSessions};
use crate::app::jobs::study_episodes::{self, EpisodeStarter};
use crate::app::jobs::training::{self, OutFolder, TrainPlan};
use crate::app::learning::LearningSession;
use crate::app::live::LiveState;
use crate::app::observe::{MappingTrace, ObserveState};
use crate::app::practice::PracticeState;
use crate::app::proxy::ProxyTest;
use crate::app::record::RecordRun;
use crate::app::recording::{RecordingRun, RecordingSession};
use crate::app::replay::ReplayState;
use crate::app::session_slot::SessionMessage;
use crate::app::shell::{App, LockedView, Views};
use crate::app::study::StudyState;
use crate::app::train::{self, TrainState};
use crate::app::trajectory::TrajectoryPlayback;
use crate::app::view_id::ViewId;
use crate::app::work::{Effect, Message};
use crate::experiments::Masking;
use crate::inference::UpdateRule;
use crate::mapping::checkpoint::{BUNDLED_NAME, BUNDLED_PATH, Checkpoint};
use crate::mapping::config::Target;
use crate::mapping::run::RunSettings;
use crate::reactions::features::Stride;
use crate::reactions::live::Wakeup;
use crate::robotaxi::EpisodeConfig;
use crate::session::Session;
use crate::session::format::Task;
use crate::sorting::builtin::builtin;
use crate::sorting::table::Table;
use crate::terminal::{self, Ending, Event, Screen};
use crate::ui::shell::{AppView, Drawn};
use crate::ui::theme::Theme;

/// The seed of the episodes the application starts with.
const START_SEED: u64 = 0;
/// The bundled session Observe opens on, inside the repository.
const BUNDLED_SESSION: &str = "sessions/sim-00-mixed-seed2020";
const BUNDLED_SESSIONS: &str = "sessions";
/// Where the Train view writes its runs (`runs/train-1`, ...), beside where it is run.
const VIEW_RUNS: &str = "runs";
/// Where the Evaluate view keeps the SIMULATED robot cohort it ranks (written once).
const VIEW_ROBOT_COHORT: &str = "runs/robot-cohort-seed0";

fn bundled(relative: &str) -> Result<std::path::PathBuf> {
    Ok(crate::bundled::path(relative)?)
}

/// The first built-in robot trajectory on the standard table.
pub fn first_trajectory() -> Result<(crate::sorting::trajectory::Trajectory, Table)> {
    let trajectory = builtin()?.into_iter().next().context("no built-in trajectory")?;
    Ok((trajectory, Table::standard()))
}

fn open_session(dir: &std::path::Path) -> Result<Session> {
    Session::open(dir).with_context(|| format!("opening the session {}", dir.display()))
}

/// What the bundled checkpoint reads in a Robotaxi session's reactions, and the stride
/// it pools them with.
fn mapping_of(session: &Session) -> Result<(MappingTrace, Stride)> {
    let checkpoint = Checkpoint::bundled()?;
    let stride = Stride::new(checkpoint.meta.feature_stride.unwrap_or(Stride::DEFAULT.rows()))?;
    let net = checkpoint.net()?;
    let mapping = MappingTrace::of(BUNDLED_NAME, &net, session, stride, UpdateRule::BAYES)
        .with_context(|| {
            format!("reading {} with the bundled checkpoint {BUNDLED_PATH}", session.dir.display())
        })?;
    Ok((mapping, stride))
}

/// A Robotaxi session observed with the bundled checkpoint's reading of it, beside `robot`.
pub fn observe(
    session_dir: &std::path::Path,
    robot: crate::sorting::trajectory::Trajectory,
    table: Table,
) -> Result<ObserveState> {
    let session = open_session(session_dir)?;
    let (mapping, stride) = mapping_of(&session)?;
    Ok(ObserveState::new(&session, Some(mapping), robot, table, stride)?)
}

/// Any session replayed: a Robotaxi one with the bundled checkpoint's reading of it, a
/// robot one with its reactions.
pub fn replay(session_dir: &std::path::Path) -> Result<ReplayState> {
    let session = open_session(session_dir)?;
    for note in &session.recovered {
        eprintln!("note: {note}");
    }
    if session.meta.task == Task::Sorting || session.frame_count() == 0 {
        return Ok(ReplayState::of(&session, None, Stride::DEFAULT)?);
    }
    let (mapping, stride) = mapping_of(&session)?;
    Ok(ReplayState::of(&session, Some(mapping), stride)?)
}

/// The application as it opens without arguments: a bundled session observed and
/// replayed with the bundled checkpoint, the first built-in robot trajectory, a
/// practice drive on seed 0 and a live session, each ready to record with the
/// simulated observer.
pub fn start() -> Result<App> {
    start_with(bundled_live()?, bundled_practice()?)
}

/// The application as [`start`] opens it, its Live and Practice views recording the
/// reactions of the OpenFace `started` names or of the LSL stream `lsl_openface` names,
/// the Live view's sessions published as `lsl` asks.
pub(super) fn start_on(
    started: &OpenFaceArgs,
    lsl_openface: &LslOpenFaceArgs,
    lsl: &LslArgs,
) -> Result<App> {
    let live = LiveState::new(app_live_setup(started, lsl_openface, lsl)?);
    start_with(live, PracticeState::new(app_practice_setup(started, lsl_openface)?))
}

/// The Live view as the application opens it: Enter starts a session of the bundled
/// checkpoint and the simulated observer, recorded into `sessions-recorded/`.
pub fn bundled_live() -> Result<LiveState> {
    Ok(LiveState::new(app_live_setup(
        &OpenFaceArgs::default(),
        &LslOpenFaceArgs::default(),
        &LslArgs::default(),
    )?))
}

/// The Practice view as the application opens it: `robotaxi drive`'s defaults (the
/// field of seed 0, the simulated observer) recorded into `sessions-recorded/`.
pub fn bundled_practice() -> Result<PracticeState> {
    Ok(PracticeState::new(app_practice_setup(
        &OpenFaceArgs::default(),
        &LslOpenFaceArgs::default(),
    )?))
}

/// The application as [`start`] opens it, its Live view on `live` and its Practice
/// view on `practice`.
pub fn start_with(live: LiveState, practice: PracticeState) -> Result<App> {
    let (trajectory, table) = first_trajectory()?;
    let session = open_session(&bundled(BUNDLED_SESSION)?)?;
    let (mapping, stride) = mapping_of(&session)?;
    let replay = ReplayState::of(&session, Some(mapping.clone()), stride)?;
    let proxy = ProxyTest::new(&session, Masking::seeded(START_SEED), None, false, stride)?;
    let annotate = AnnotateState::new(&session, false, stride)?;
    let observe =
        ObserveState::new(&session, Some(mapping), trajectory.clone(), table.clone(), stride)?;
    let sorting = TrajectoryPlayback::new(trajectory.id.clone(), trajectory, table);
    let train = TrainState::new(bundled_training()?, train::VIEW_SEARCH_TRIALS);
    let evaluate = EvaluateState::new(bundled_evaluation()?);
    Ok(App::new(Views {
        observe,
        replay,
        sorting,
        practice,
        train,
        evaluate,
        proxy,
        annotate,
        live,
    }))
}

/// What the Evaluate view evaluates by default: the bundled run on the bundled sessions,
/// plain Bayes, H3 on a small SIMULATED robot cohort, H2 with a few SIMULATED persons.
pub fn bundled_evaluation() -> Result<EvaluatePlan> {
    Ok(EvaluatePlan {
        run: bundled(BUNDLED_PATH)?,
        sessions: vec![bundled(BUNDLED_SESSIONS)?],
        rule: UpdateRule::BAYES,
        seed: 0,
        prior_repetitions: evaluate::PRIOR_REPETITIONS,
        robot: RobotSessions::Simulated {
            subjects: evaluate::ROBOT_SUBJECTS,
            dir: std::path::PathBuf::from(VIEW_ROBOT_COHORT),
        },
        online_trials: evaluate::ONLINE_TRIALS,
        online_steps: EpisodeConfig::STUDY.steps,
    })
}

/// What the Train view trains by default: the bundled sessions, the paper's set, a few
/// epochs and one final model, into the first free `runs/train-N`.
pub fn bundled_training() -> Result<TrainPlan> {
    Ok(TrainPlan {
        sessions: vec![bundled(BUNDLED_SESSIONS)?],
        stride: Stride::DEFAULT,
        settings: RunSettings {
            repetitions: 1,
            max_epochs: train::VIEW_EPOCHS,
            ..RunSettings::paper(Target::Reward, 0)
        },
        out: OutFolder::FirstFreeIn(std::path::PathBuf::from(VIEW_RUNS)),
    })
}

/// Runs the application on `view`, looking and taking the mouse as `look` says, until
/// the person leaves or the terminal goes away; returns its final state and how it ended.
pub fn open(mut app: App, view: ViewId, look: &ViewArgs) -> Result<(App, Ending)> {
    let theme = look.theme.load()?;
    require_terminal(None)?;
    app.update(Action::ShowView(view));
    let mut screen = AppScreen::of(app, theme, look.mouse);
    let ended = run(&mut screen);
    let mut app = screen.app;
    finish_live_on_exit(&mut app.views.live, &ended);
    finish_practice_on_exit(&mut app.views.practice, &ended);
    let ending = ended.context("running the terminal application")?;
    Ok((app, ending))
}

/// The application about to be locked on one view, with everything that can fail
/// checked first: a command starts recording only when nothing but the terminal itself
/// can fail before the application runs.
pub struct LockedStart {
    theme: Theme,
    mouse: bool,
}

impl LockedStart {
    pub fn new(look: &ViewArgs) -> Result<Self> {
        let theme = look.theme.load()?;
        require_terminal(None)?;
        Ok(Self { theme, mouse: look.mouse })
    }

    /// Runs the application locked on `recording`, whose session's clock
    /// started at `started`, until it is recorded to its end, the person leaves or the
    /// terminal goes away; returns it and how the application ended (a terminal that
    /// failed is said after the command finished what it recorded).
    pub fn open_recording(
        self,
        recording: RecordRun,
        started: Instant,
    ) -> Result<(RecordRun, std::io::Result<Ending>)> {
        let app = App::locked_on(LockedView::Record(recording));
        let mut screen = AppScreen::of(app, self.theme, self.mouse);
        screen.clock_since = Some(started);
        let ended = run(&mut screen);
        match screen.app.views {
            LockedView::Record(recording) => Ok((recording, ended)),
            LockedView::Study(_) => bail!("the application lost the recording it was locked on"),
        }
    }

    /// Runs the application locked on `study`, its episodes started by `starter`, until
    /// the participant leaves or the terminal goes away; returns it, its starter (for
    /// what it leaves to finish) and how the application ended.
    pub fn open_study(
        self,
        study: StudyState,
        starter: Box<dyn EpisodeStarter>,
    ) -> Result<(StudyState, Box<dyn EpisodeStarter>, std::io::Result<Ending>)> {
        let app = App::locked_on(LockedView::Study(study));
        let mut screen = AppScreen::of(app, self.theme, self.mouse);
        screen.starter = Some(starter);
        let ended = run(&mut screen);
        match (screen.app.views, screen.starter) {
            (LockedView::Study(study), Some(starter)) => Ok((study, starter, ended)),
            _ => bail!("the application lost the study it was locked on"),
        }
    }
}

/// Runs `screen` in the terminal until it quits or the terminal goes away.
fn run<S: Performed>(screen: &mut AppScreen<S>) -> std::io::Result<Ending> {
    let ended = terminal::run(screen);
    // A training still going stops at its next epoch; what it finished stays saved.
    for cancel in screen.training.iter().chain(&screen.evaluation) {
        cancel.store(true, Ordering::Relaxed);
    }
    ended
}

/// Appends a proxy-test answer entered at `unix_ms` to the session in `dir`; says where,
/// or why not.
pub fn save_proxy_answer(
    dir: &std::path::Path,
    answer: crate::session::format::ProxyAnswer,
    unix_ms: u64,
) -> Result<String, String> {
    let answer = crate::session::format::ProxyAnswer { unix_ms: Some(unix_ms), ..answer };
    crate::session::recorder::append_proxy_answer(dir, &answer)
        .map(|()| dir.join(crate::session::format::PROXY_FILE).display().to_string())
        .map_err(|error| format!("not stored: {}", crate::report::one_line(&error)))
}

/// Replaces the annotations of the session in `dir`; says where, or why not.
pub fn save_annotations(
    dir: &std::path::Path,
    annotations: &crate::reactions::annotations::Annotations,
) -> Result<String, String> {
    crate::session::recorder::save_annotations(dir, annotations)
        .map(|()| dir.join(crate::session::format::ANNOTATIONS_FILE).display().to_string())
        .map_err(|error| format!("not saved: {}", crate::report::one_line(&error)))
}

fn unix_ms() -> u64 {
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    now.map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

/// A seed from the clock, for what must differ from run to run (a proxy test's colours).
pub fn clock_seed() -> u64 {
    unix_ms()
}

/// The application as the event loop runs it: its state, its theme, and the work it
/// started in the background.
pub struct AppScreen<S = Views> {
    app: App<S>,
    theme: Theme,
    /// Whether the terminal reports the mouse (`--mouse`).
    mouse: bool,
    /// The cancel flag of the training running in the background.
    training: Option<Arc<AtomicBool>>,
    /// The cancel flag of the evaluation running in the background.
    evaluation: Option<Arc<AtomicBool>>,
    /// When the event loop last measured a tick: a session started now counts its clock
    /// from there, so its ticks add up to the time since its start.
    last_tick: Instant,
    /// When the clock of a session started before the application began: the first
    /// tick counts from there.
    clock_since: Option<Instant>,
    /// What starts a study's episodes, in an application locked on a study.
    starter: Option<Box<dyn EpisodeStarter>>,
}

impl<S> AppScreen<S> {
    fn of(app: App<S>, theme: Theme, mouse: bool) -> Self {
        Self {
            app,
            theme,
            mouse,
            training: None,
            evaluation: None,
            last_tick: Instant::now(),
            clock_since: None,
            starter: None,
        }
    }

    pub fn app(&self) -> &App<S> {
        &self.app
    }
}

impl AppScreen {
    /// The application drawn in `theme`, without the mouse, to run on any backend
    /// ([`terminal::run_on`]).
    pub fn new(app: App, theme: Theme) -> Self {
        Self::of(app, theme, false)
    }
}

/// How the runtime performs the work an application's views ask for.
trait Performed: Drawn {
    fn perform(screen: &mut AppScreen<Self>, effect: Effect, events: &Sender<Event>);
}

/// Of the views an application is locked on, only a study asks for work (its episodes
/// started and finalised, its progress saved), performed at once with its starter.
impl Performed for LockedView {
    fn perform(screen: &mut AppScreen<Self>, effect: Effect, _: &Sender<Event>) {
        if let (Effect::Study(effect), Some(starter)) = (effect, screen.starter.as_deref_mut()) {
            let message = study_episodes::perform(effect, starter, screen.last_tick);
            screen.app.receive(Message::Study(message));
        }
    }
}

impl Performed for Views {
    fn perform(screen: &mut AppScreen, effect: Effect, events: &Sender<Event>) {
        screen.perform_effect(effect, events);
    }
}

impl AppScreen {
    fn perform_effect(&mut self, effect: Effect, events: &Sender<Event>) {
        match effect {
            Effect::Train(plan) => {
                let started = spawn_work("training", events, move |send, cancel| {
                    training::run_training(&plan, &|message| send(Message::Train(message)), cancel);
                });
                match started {
                    Ok(cancel) => self.training = Some(cancel),
                    Err(error) => self.app.receive(Message::Train(training::TrainMessage::Failed(
                        format!("starting a thread: {error}"),
                    ))),
                }
            }
            Effect::Evaluate(plan) => {
                let started = spawn_work("evaluation", events, move |send, cancel| {
                    let send = |message| send(Message::Evaluate(message));
                    evaluation::run_evaluation(&plan, &send, cancel);
                });
                match started {
                    Ok(cancel) => self.evaluation = Some(cancel),
                    Err(error) => self.app.receive(Message::Evaluate(
                        evaluation::EvaluateMessage::Failed(format!("starting a thread: {error}")),
                    )),
                }
            }
            Effect::SaveProxyAnswer { dir, answer } => {
                let outcome = save_proxy_answer(&dir, answer, unix_ms());
                self.app.receive(Message::ProxySaved(outcome));
            }
            Effect::SaveAnnotations { dir, annotations } => {
                let outcome = save_annotations(&dir, &annotations);
                self.app.receive(Message::AnnotationsSaved(outcome));
            }
            Effect::StartLive(setup) => {
                let started = LearningSession::start(*setup, self.last_tick);
                if let Ok(session) = &started {
                    session.wake_on_reactions(wake_loop(events));
                }
                self.app.receive(Message::Live(SessionMessage::Started(reported(started))));
            }
            Effect::FinishLive { session, reason } => {
                let finished = reported(session.finish(&reason));
                self.app.receive(Message::Live(SessionMessage::Finished(finished)));
            }
            Effect::StartPractice(setup) => {
                let started = RecordingSession::start(*setup, self.last_tick);
                if let Ok(session) = &started {
                    session.wake_on_reactions(wake_loop(events));
                }
                self.app.receive(Message::Practice(SessionMessage::Started(reported(started))));
            }
            Effect::FinishPractice { session, reason } => {
                let finished = reported(session.finish(&reason));
                self.app.receive(Message::Practice(SessionMessage::Finished(finished)));
            }
            // None of the nine views runs a study.
            Effect::Study(_) => {}
            Effect::CancelTraining => cancel(self.training.as_deref()),
            Effect::CancelEvaluation => cancel(self.evaluation.as_deref()),
        }
    }
}

/// A session started or finalised, as its view takes it in: the session, or why not
/// in one line.
fn reported<T>(result: Result<T, impl std::error::Error + 'static>) -> Result<Box<T>, String> {
    result.map(Box::new).map_err(|error| crate::report::one_line(&error))
}

/// Wakes the event loop for a session's reactions, so a tick takes them in at once.
fn wake_loop(events: &Sender<Event>) -> Wakeup {
    let events = events.clone();
    Wakeup::new(move || {
        let _ = events.send(Event::Reactions);
    })
}

/// Runs `work` on a thread of its own, what it reports sent on the event channel;
/// returns the flag that cancels it.
fn spawn_work(
    name: &str,
    events: &Sender<Event>,
    work: impl FnOnce(&(dyn Fn(Message) + Sync), &AtomicBool) + Send + 'static,
) -> std::io::Result<Arc<AtomicBool>> {
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    let events = events.clone();
    std::thread::Builder::new().name(name.to_owned()).spawn(move || {
        let send = |message| {
            let _ = events.send(Event::Message(message));
        };
        work(&send, &flag);
    })?;
    Ok(cancel)
}

fn cancel(flag: Option<&AtomicBool>) {
    if let Some(flag) = flag {
        flag.store(true, Ordering::Relaxed);
    }
}

impl<S: Performed> Screen for AppScreen<S> {
    fn action_for(&self, key: KeyEvent) -> Option<Action> {
        self.app.action_for(key)
    }

    fn update(&mut self, action: Action) {
        let action = match action {
            Action::Tick(elapsed) => {
                let now = Instant::now();
                let elapsed = self.clock_since.take().map_or(elapsed, |since| now - since);
                self.last_tick = now;
                Action::Tick(elapsed)
            }
            other => other,
        };
        self.app.update(action);
    }

    fn mouse(&self) -> bool {
        self.mouse
    }

    fn action_for_mouse(&self, mouse: MouseEvent, area: Rect) -> Option<Action> {
        crate::ui::shell::mouse_action(&self.app, &self.theme, mouse, area)
    }

    fn draw(&self, frame: &mut Frame) {
        frame.render_widget(AppView { app: &self.app, theme: &self.theme }, frame.area());
    }

    fn should_quit(&self) -> bool {
        self.app.should_quit()
    }

    fn animating(&self) -> bool {
        self.app.animating()
    }

    fn receive(&mut self, message: Message) {
        self.app.receive(message);
    }

    /// Work reported at once may ask for more (a study's episode saved, then its
    /// progress): all of it is done before the next frame.
    fn perform(&mut self, events: &Sender<Event>) {
        loop {
            let effects = self.app.take_effects();
            if effects.is_empty() {
                return;
            }
            for effect in effects {
                S::perform(self, effect, events);
            }
        }
    }
}
