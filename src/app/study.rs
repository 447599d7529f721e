//! A participant going through a study (the paper's protocol, Appx. B.3): the
//! instructions, a practice drive, then for each observed episode a (cosmetic) vehicle
//! lease, the episode, and its settlement on the payout ledger; a summary at the end.
//!
//! Progress is saved after every episode, so an aborted or interrupted study resumes at
//! the next episode with its ledger. Starting an episode, finalising its session and
//! saving the progress touch files, so the study asks for them as effects
//! ([`StudyEffect`]) and takes in what the runtime reports ([`StudyState::receive`]).

use std::path::PathBuf;
use std::time::Instant;

use super::action::Action;
use super::episode::Playback;
use super::jobs::study_episodes::{
    EpisodeAsk, EpisodeStarter, Recorded, StudyEffect, StudyEpisode, StudyMessage, perform,
};
use super::keymap::{
    Binding, CONFIRM, STUDY_DONE, STUDY_LEASE, STUDY_PRACTICE, STUDY_TEXT, STUDY_WATCH,
};
use super::recording::ShownSnapshot;
use super::view::{Outcome, View};
use super::work::Effect;
use crate::study::ledger::Entry;
use crate::study::progress::{Done, Progress, ProgressError, Status};
use crate::study::protocol::Protocol;

/// Why an episode stopped when the participant or experimenter aborted the study.
const ABORTED: &str = "the study was aborted";

/// Which of the study's episodes a stage waits on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Waited {
    Practice,
    /// Observed episode `episode`, leased with vehicle `selected`.
    Episode {
        episode: usize,
        selected: usize,
        vehicle: String,
    },
    Robot {
        trajectory: usize,
    },
}

/// Where the participant is.
pub enum Stage {
    Instructions,
    PracticeIntro,
    Practice(Box<dyn StudyEpisode>),
    PracticeDone {
        points: i64,
    },
    Lease {
        episode: usize,
        selected: usize,
    },
    Watching {
        episode: usize,
        vehicle: String,
        run: Box<dyn StudyEpisode>,
    },
    Settled {
        entry: Entry,
    },
    /// Before robot trajectory `trajectory` (after the Robotaxi episodes).
    RobotIntro {
        trajectory: usize,
    },
    WatchingRobot {
        trajectory: usize,
        run: Box<dyn StudyEpisode>,
    },
    /// An episode asked to start; the runtime is starting it.
    Starting(Waited),
    /// An episode over, its session handed over to be finalised.
    Saving(Waited),
    Summary,
    Aborted,
}

/// Where a run of the study starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resume {
    /// Nothing was recorded yet: from the instructions.
    Instructions,
    /// At the lease of observed episode `n` (from 0).
    Episode(usize),
    /// At robot trajectory `n` (from 0), the episodes done.
    Trajectory(usize),
    /// Everything is done: the summary.
    Summary,
}

/// Where a run starts given the progress saved: the practice or an episode recorded
/// means the instructions and practice were seen.
fn resume_point(protocol: &Protocol, progress: &Progress) -> Resume {
    let next = progress.next_episode();
    if next >= protocol.episodes.len() {
        if progress.trajectories.len() < protocol.trajectories.len() {
            Resume::Trajectory(progress.trajectories.len())
        } else {
            Resume::Summary
        }
    } else if !progress.episodes.is_empty() || progress.practice.is_some() {
        Resume::Episode(next)
    } else {
        Resume::Instructions
    }
}

/// Whether an episode is playing (not paused, not over).
fn is_playing(run: &dyn StudyEpisode) -> bool {
    match run.snapshot().episode {
        ShownSnapshot::Robotaxi(episode) => {
            matches!(episode.playback, Playback::Playing { .. } | Playback::Driving { .. })
        }
        ShownSnapshot::Sorting(trajectory) => trajectory.playing,
    }
}

/// The study flow for one participant.
pub struct StudyState {
    protocol: Protocol,
    progress: Progress,
    progress_path: PathBuf,
    stage: Stage,
    confirming_abort: bool,
    /// The abort prompt paused the running episode, so declining plays it on.
    paused_for_prompt: bool,
    /// The last problem (an episode that failed to start or save), shown until the next step.
    problem: Option<String>,
    /// The participant left (the study is over, or they quit between episodes).
    quit: bool,
    effects: Vec<StudyEffect>,
}

impl StudyState {
    /// Loads the participant's progress (resuming at the next episode) and begins.
    pub fn new(
        protocol: Protocol,
        participant: &str,
        progress_path: PathBuf,
    ) -> Result<Self, ProgressError> {
        let mut progress = Progress::load_or_new(&progress_path, &protocol.name, participant)?;
        progress.status = Status::InProgress;
        let stage = match resume_point(&protocol, &progress) {
            Resume::Instructions => Stage::Instructions,
            Resume::Episode(episode) => Stage::Lease { episode, selected: 0 },
            Resume::Trajectory(trajectory) => Stage::RobotIntro { trajectory },
            Resume::Summary => Stage::Summary,
        };
        Ok(Self {
            protocol,
            progress,
            progress_path,
            stage,
            confirming_abort: false,
            paused_for_prompt: false,
            problem: None,
            quit: false,
            effects: Vec::new(),
        })
    }

    pub fn update(&mut self, action: Action) {
        if matches!(self.stage, Stage::Starting(_) | Stage::Saving(_)) {
            return;
        }
        if self.confirming_abort {
            self.answer_abort(action);
            return;
        }
        if matches!(action, Action::Abort) && self.is_running_study() {
            self.ask_abort();
            return;
        }
        if matches!(action, Action::Quit) && self.episode_running() {
            self.ask_abort();
            return;
        }
        if matches!(action, Action::Quit) {
            self.quit = true;
            return;
        }
        let stage = std::mem::replace(&mut self.stage, Stage::Summary);
        self.stage = self.advance(stage, action);
    }

    fn advance(&mut self, stage: Stage, action: Action) -> Stage {
        match (stage, action) {
            (Stage::Instructions, Action::Confirm) => match self.protocol.practice_seed {
                Some(_) => Stage::PracticeIntro,
                None => self.lease(0),
            },
            (Stage::PracticeIntro, Action::Confirm) => {
                let seed = self.protocol.practice_seed.unwrap_or_default();
                self.start(EpisodeAsk::Practice { seed }, Waited::Practice)
            }
            (Stage::Practice(mut run), action) => {
                run.update(action);
                if run.is_finished() {
                    self.finish(run, Waited::Practice)
                } else {
                    Stage::Practice(run)
                }
            }
            (Stage::PracticeDone { .. }, Action::Confirm) => {
                self.lease(self.progress.next_episode())
            }
            (Stage::Lease { episode, selected }, Action::SelectPrevious) => {
                Stage::Lease { episode, selected: selected.saturating_sub(1) }
            }
            (Stage::Lease { episode, selected }, Action::SelectNext) => {
                let last = self.protocol.vehicles.len().saturating_sub(1);
                Stage::Lease { episode, selected: (selected + 1).min(last) }
            }
            (Stage::Lease { episode, selected }, Action::Confirm) => {
                self.start_episode(episode, selected)
            }
            (Stage::Watching { episode, vehicle, mut run }, action) => {
                run.update(action);
                if run.is_finished() {
                    self.finish(run, Waited::Episode { episode, selected: 0, vehicle })
                } else {
                    Stage::Watching { episode, vehicle, run }
                }
            }
            (Stage::Settled { .. }, Action::Confirm) => self.lease(self.progress.next_episode()),
            (Stage::RobotIntro { trajectory }, Action::Confirm) => {
                self.start_trajectory(trajectory)
            }
            (Stage::WatchingRobot { trajectory, mut run }, action) => {
                run.update(action);
                if run.is_finished() {
                    self.finish(run, Waited::Robot { trajectory })
                } else {
                    Stage::WatchingRobot { trajectory, run }
                }
            }
            (Stage::Summary | Stage::Aborted, Action::Confirm) => {
                self.quit = true;
                Stage::Summary
            }
            (stage, _) => stage,
        }
    }

    /// Takes in what the runtime reported of the work the study asked for.
    pub fn receive(&mut self, message: StudyMessage) {
        let stage = std::mem::replace(&mut self.stage, Stage::Summary);
        self.stage = match (stage, message) {
            (Stage::Starting(waited), StudyMessage::Started(started)) => {
                self.started(waited, started)
            }
            (Stage::Saving(waited), StudyMessage::Finished(recorded)) => {
                self.saved(waited, recorded)
            }
            // An episode started after the study moved on (aborted) is not shown.
            (stage, StudyMessage::Started(Ok(run))) => {
                self.effects.push(StudyEffect::Finish { episode: run, reason: ABORTED.into() });
                stage
            }
            (stage, StudyMessage::Finished(Err(e))) => {
                self.problem =
                    Some(format!("the aborted episode's session could not be finalised: {e}"));
                stage
            }
            (stage, StudyMessage::ProgressSaved(Err(e))) => {
                self.problem = Some(e);
                stage
            }
            (stage, _) => stage,
        };
    }

    /// Performs the work the study asked for as the runtime does, until none is left,
    /// episodes started by `starter` at `now`: for a command finishing the study after
    /// its application closed.
    pub fn perform_pending(&mut self, starter: &mut dyn EpisodeStarter, now: Instant) {
        while !self.effects.is_empty() {
            for effect in std::mem::take(&mut self.effects) {
                let message = perform(effect, starter, now);
                self.receive(message);
            }
        }
    }

    /// Asks whether to abort, the running episode paused meanwhile (its reactions are
    /// still recorded): nothing is shown that the participant cannot watch.
    fn ask_abort(&mut self) {
        self.confirming_abort = true;
        self.paused_for_prompt = false;
        if let Some(run) = self.running_episode() {
            if is_playing(run.as_ref()) {
                run.update(Action::TogglePlay);
                self.paused_for_prompt = true;
            }
        }
    }

    fn answer_abort(&mut self, action: Action) {
        match action {
            Action::Confirm => {
                self.confirming_abort = false;
                self.abort(ABORTED);
            }
            Action::Decline | Action::Quit | Action::Abort => {
                self.confirming_abort = false;
                if std::mem::take(&mut self.paused_for_prompt) {
                    if let Some(run) = self.running_episode() {
                        run.update(Action::TogglePlay);
                    }
                }
            }
            Action::Tick(_) => {
                let stage = std::mem::replace(&mut self.stage, Stage::Summary);
                self.stage = self.advance(stage, action);
            }
            _ => {}
        }
    }

    /// The episode being shown, if one is.
    fn running_episode(&mut self) -> Option<&mut Box<dyn StudyEpisode>> {
        match &mut self.stage {
            Stage::Practice(run)
            | Stage::Watching { run, .. }
            | Stage::WatchingRobot { run, .. } => Some(run),
            _ => None,
        }
    }

    /// Where running the study again starts, from the progress saved so far.
    pub fn resumes_at(&self) -> Resume {
        resume_point(&self.protocol, &self.progress)
    }

    /// Ends the study now: the running episode's session is finalised as aborted
    /// because of `reason`, progress is saved, and a later run resumes at the next
    /// episode. Also what a termination signal or a hangup does.
    pub fn abort(&mut self, reason: &str) {
        let stage = std::mem::replace(&mut self.stage, Stage::Aborted);
        match stage {
            Stage::Practice(run)
            | Stage::Watching { run, .. }
            | Stage::WatchingRobot { run, .. } => {
                self.effects.push(StudyEffect::Finish { episode: run, reason: reason.to_owned() });
            }
            Stage::Summary => {
                self.stage = Stage::Summary;
                return;
            }
            _ => {}
        }
        self.progress.status = Status::Aborted;
        self.save();
    }

    fn lease(&mut self, episode: usize) -> Stage {
        if episode >= self.protocol.episodes.len() {
            self.next_trajectory()
        } else {
            Stage::Lease { episode, selected: 0 }
        }
    }

    /// The next robot trajectory, or the end of the study.
    fn next_trajectory(&mut self) -> Stage {
        let trajectory = self.progress.trajectories.len();
        if trajectory < self.protocol.trajectories.len() {
            Stage::RobotIntro { trajectory }
        } else {
            self.progress.status = Status::Complete;
            self.save();
            Stage::Summary
        }
    }

    fn start_episode(&mut self, episode: usize, selected: usize) -> Stage {
        let vehicle = self.protocol.vehicles.get(selected).cloned().unwrap_or_default();
        let Some(plan) = self.protocol.episodes.get(episode).cloned() else {
            return self.lease(episode);
        };
        let ask = EpisodeAsk::Observed { index: episode, plan, vehicle: vehicle.clone() };
        self.start(ask, Waited::Episode { episode, selected, vehicle })
    }

    fn start_trajectory(&mut self, trajectory: usize) -> Stage {
        let Some(plan) = self.protocol.trajectories.get(trajectory).cloned() else {
            return self.next_trajectory();
        };
        self.start(EpisodeAsk::Trajectory { index: trajectory, plan }, Waited::Robot { trajectory })
    }

    /// Asks for `ask` to start; the stage waits on it.
    fn start(&mut self, ask: EpisodeAsk, waited: Waited) -> Stage {
        self.effects.push(StudyEffect::Start(ask));
        Stage::Starting(waited)
    }

    /// The episode `waited` on started (it is shown), or why not (its intro again).
    fn started(&mut self, waited: Waited, started: Result<Box<dyn StudyEpisode>, String>) -> Stage {
        match (waited, started) {
            (Waited::Practice, Ok(run)) => {
                self.problem = None;
                Stage::Practice(run)
            }
            (Waited::Episode { episode, vehicle, .. }, Ok(run)) => {
                self.problem = None;
                Stage::Watching { episode, vehicle, run }
            }
            (Waited::Robot { trajectory }, Ok(run)) => {
                self.problem = None;
                Stage::WatchingRobot { trajectory, run }
            }
            (Waited::Practice, Err(e)) => {
                self.problem = Some(format!("the practice episode could not start: {e}"));
                Stage::PracticeIntro
            }
            (Waited::Episode { episode, selected, .. }, Err(e)) => {
                self.problem = Some(format!("episode {} could not start: {e}", episode + 1));
                Stage::Lease { episode, selected }
            }
            (Waited::Robot { trajectory }, Err(e)) => {
                self.problem =
                    Some(format!("robot trajectory {} could not start: {e}", trajectory + 1));
                Stage::RobotIntro { trajectory }
            }
        }
    }

    /// Hands the episode that ended over to be finalised; the stage waits on it.
    fn finish(&mut self, run: Box<dyn StudyEpisode>, waited: Waited) -> Stage {
        self.effects.push(StudyEffect::Finish { episode: run, reason: ABORTED.to_owned() });
        Stage::Saving(waited)
    }

    /// The episode `waited` on was finalised (it counts), or why not.
    fn saved(&mut self, waited: Waited, recorded: Result<Recorded, String>) -> Stage {
        match (waited, recorded) {
            (Waited::Practice, Ok(recorded)) => {
                self.progress.practice = Some(recorded.session);
                self.save();
                Stage::PracticeDone { points: recorded.points }
            }
            (Waited::Practice, Err(e)) => {
                self.problem = Some(format!("the practice session could not be saved: {e}"));
                Stage::PracticeDone { points: 0 }
            }
            (Waited::Episode { episode, vehicle, .. }, Ok(recorded)) => {
                let done =
                    Done { episode, session: recorded.session, vehicle, points: recorded.points };
                let entry = self.progress.settle(done, self.protocol.payout);
                self.save();
                Stage::Settled { entry }
            }
            (Waited::Episode { episode, .. }, Err(e)) => {
                self.problem =
                    Some(format!("episode {}'s session could not be saved: {e}", episode + 1));
                self.progress.status = Status::Aborted;
                self.save();
                Stage::Aborted
            }
            (Waited::Robot { .. }, Ok(recorded)) => {
                self.progress.trajectories.push(recorded.session);
                self.save();
                self.next_trajectory()
            }
            (Waited::Robot { trajectory }, Err(e)) => {
                self.problem = Some(format!(
                    "robot trajectory {}'s session could not be saved: {e}",
                    trajectory + 1
                ));
                self.progress.status = Status::Aborted;
                self.save();
                Stage::Aborted
            }
        }
    }

    /// Asks for the progress to be saved as it is now.
    fn save(&mut self) {
        let progress = Box::new(self.progress.clone());
        self.effects.push(StudyEffect::SaveProgress { path: self.progress_path.clone(), progress });
    }

    fn episode_running(&self) -> bool {
        matches!(
            self.stage,
            Stage::Practice(_) | Stage::Watching { .. } | Stage::WatchingRobot { .. }
        )
    }

    fn is_running_study(&self) -> bool {
        !matches!(self.stage, Stage::Summary | Stage::Aborted)
    }

    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    pub fn protocol(&self) -> &Protocol {
        &self.protocol
    }

    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    pub fn balance(&self) -> f64 {
        self.progress.ledger(self.protocol.payout).balance()
    }

    pub fn confirming_abort(&self) -> bool {
        self.confirming_abort
    }

    pub fn problem(&self) -> Option<&str> {
        self.problem.as_deref()
    }
}

/// The study as the view an application is locked on: the help is the application's,
/// the rest the study's, and the application closes when the participant leaves.
impl View for StudyState {
    fn keys(&self) -> Vec<Binding> {
        let keys = if self.confirming_abort {
            CONFIRM
        } else {
            match self.stage {
                Stage::Practice(_) => STUDY_PRACTICE,
                Stage::Watching { .. } | Stage::WatchingRobot { .. } => STUDY_WATCH,
                Stage::Lease { .. } => STUDY_LEASE,
                Stage::Summary | Stage::Aborted => STUDY_DONE,
                _ => STUDY_TEXT,
            }
        };
        keys.to_vec()
    }

    fn update(&mut self, action: Action) -> Outcome {
        if action == Action::ToggleHelp {
            return Outcome::Ignored;
        }
        StudyState::update(self, action);
        Outcome::Used
    }

    /// Time matters while an episode runs.
    fn animating(&self) -> bool {
        self.episode_running()
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        self.effects.drain(..).map(Effect::Study).collect()
    }

    fn is_done(&self) -> bool {
        self.quit
    }
}

#[cfg(test)]
mod tests {
    use std::cell::RefCell;
    use std::path::Path;
    use std::rc::Rc;
    use std::time::Duration;

    use std::time::Instant;

    use super::*;
    use crate::app::capture::ReactionPlan;
    use crate::app::jobs::study_episodes::EpisodeError;
    use crate::app::recording::RecordingSession;
    use crate::app::recording::RecordingSetup;
    use crate::app::trajectory_recording::TrajectorySession;
    use crate::app::trajectory_recording::TrajectorySetup;
    use crate::reactions::observer::{Difficulty, Population};
    use crate::robotaxi::{EpisodeConfig, Heading};
    use crate::session::Session;
    use crate::session::format::Status as SessionStatus;
    use crate::session::plan::{Feed, ShownEpisode};
    use crate::study::protocol::{EpisodePlan, TrajectoryPlan};

    /// Starts real live sessions (simulated observer) in a temporary folder, logging
    /// what the flow asked for.
    struct Starter {
        dir: PathBuf,
        log: Rc<RefCell<Vec<String>>>,
    }

    impl Starter {
        fn start(
            &self,
            name: String,
            episode: Feed,
            start: Instant,
        ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
            self.log.borrow_mut().push(format!("start {name}"));
            let population = Population::new(1, Difficulty::Easy);
            let setup = RecordingSetup {
                sessions_dir: self.dir.clone(),
                name: Some(name),
                participant: "p7".into(),
                condition: "observe".into(),
                notes: String::new(),
                episode,
                steps_per_second: 10.0,
                reactions: ReactionPlan::Simulated { population, person: 0, session: 0 },
                tail: Duration::from_millis(200),
                outlets: None,
            };
            Ok(Box::new(RecordingSession::start(setup, start)?))
        }
    }

    impl EpisodeStarter for Starter {
        fn practice(
            &mut self,
            seed: u64,
            start: Instant,
        ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
            self.start("p7-practice".into(), Feed::drive(seed, config()), start)
        }
        fn observed(
            &mut self,
            index: usize,
            plan: &EpisodePlan,
            vehicle: &str,
            start: Instant,
        ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
            let EpisodePlan::Agent { agent, seed } = plan else {
                panic!("the test study plays agents")
            };
            self.start(
                format!("p7-episode{index}-{vehicle}"),
                ShownEpisode::play(*agent, *seed, config()).into(),
                start,
            )
        }
        fn trajectory(
            &mut self,
            index: usize,
            plan: &TrajectoryPlan,
            start: Instant,
        ) -> Result<Box<dyn StudyEpisode>, EpisodeError> {
            let name = format!("p7-robot{index}");
            self.log.borrow_mut().push(format!("start {name}"));
            let TrajectoryPlan { file, trajectory, table } = plan.clone();
            let setup = TrajectorySetup {
                sessions_dir: self.dir.clone(),
                name: Some(name),
                participant: "p7".into(),
                condition: "observe".into(),
                notes: String::new(),
                trajectory,
                table,
                file,
                reactions: ReactionPlan::Simulated {
                    population: Population::new(1, Difficulty::Easy),
                    person: 0,
                    session: 9,
                },
                tail: Duration::from_millis(200),
                outlets: None,
            };
            Ok(Box::new(TrajectorySession::start(setup, start)?))
        }
    }

    /// A study and the starter its work is performed with, as the runtime does after
    /// every update.
    struct Driven {
        state: StudyState,
        starter: Starter,
    }

    impl Driven {
        fn new(protocol: Protocol, path: PathBuf, starter: Starter) -> Self {
            Self { state: StudyState::new(protocol, "p7", path).unwrap(), starter }
        }

        fn update(&mut self, action: Action) {
            self.state.update(action);
            self.state.perform_pending(&mut self.starter, Instant::now());
        }

        fn abort(&mut self, reason: &str) {
            self.state.abort(reason);
            self.state.perform_pending(&mut self.starter, Instant::now());
        }
    }

    impl std::ops::Deref for Driven {
        type Target = StudyState;

        fn deref(&self) -> &StudyState {
            &self.state
        }
    }

    impl std::ops::DerefMut for Driven {
        fn deref_mut(&mut self) -> &mut StudyState {
            &mut self.state
        }
    }

    /// A half-second robot trajectory (the start of a reach) and its table in `dir`.
    fn short_trajectory(dir: &Path) -> PathBuf {
        let mut trajectory = crate::sorting::builtin::builtin().unwrap().remove(0);
        trajectory.samples.truncate(20);
        let file = dir.join("reach.csv");
        std::fs::write(&file, trajectory.to_csv()).unwrap();
        std::fs::write(dir.join("table.json"), crate::sorting::Table::standard().to_json())
            .unwrap();
        file
    }

    #[test]
    fn robot_trajectories_follow_the_episodes_without_payout_and_resume() {
        let dir = tempfile::tempdir().unwrap();
        let file = short_trajectory(dir.path());
        let text = format!(
            "name = \"robots\"\nvehicles = [\"bus\"]\n[practice]\nenabled = false\n[[episode]]\nagent = \"mixed\"\n\
             [[trajectory]]\nfile = {file:?}\n[[trajectory]]\nfile = {file:?}\n"
        );
        let protocol = Protocol::parse(&text, Path::new(".")).unwrap();
        let path = Progress::path(dir.path(), "p7");
        let log = Rc::new(RefCell::new(Vec::new()));
        let starter = Starter { dir: dir.path().to_owned(), log: Rc::clone(&log) };
        let mut state = Driven::new(protocol.clone(), path.clone(), starter);
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        run_to_end(&mut state);
        let balance = state.balance();
        state.update(Action::Confirm);
        assert!(
            matches!(state.stage(), Stage::RobotIntro { trajectory: 0 }),
            "{:?}",
            state.problem()
        );
        state.update(Action::Confirm);
        assert!(matches!(state.stage(), Stage::WatchingRobot { trajectory: 0, .. }));
        assert_eq!(state.keys().len(), STUDY_WATCH.len());
        run_to_end(&mut state);
        assert!(matches!(state.stage(), Stage::RobotIntro { trajectory: 1 }));
        assert_eq!(state.progress().trajectories, ["p7-robot0"]);
        assert!((state.balance() - balance).abs() < 1e-12, "robots do not pay");
        let session = Session::open(&dir.path().join("p7-robot0")).unwrap();
        assert_eq!(session.meta.status, SessionStatus::Complete);
        assert_eq!(session.sorting.map(|s| s.shown.len()), Some(20));
        drop(state);

        let starter = Starter { dir: dir.path().to_owned(), log: Rc::clone(&log) };
        let mut resumed = Driven::new(protocol, path, starter);
        assert!(matches!(resumed.stage(), Stage::RobotIntro { trajectory: 1 }));
        resumed.update(Action::Confirm);
        run_to_end(&mut resumed);
        assert!(matches!(resumed.stage(), Stage::Summary));
        assert_eq!(resumed.progress().status, Status::Complete);
        assert_eq!(resumed.progress().trajectories, ["p7-robot0", "p7-robot1"]);
    }

    fn config() -> EpisodeConfig {
        EpisodeConfig { steps: 12, ..EpisodeConfig::STUDY }
    }

    const STUDY: &str = "name = \"test study\"\nvehicles = [\"bus\", \"van\"]\n\
        [[episode]]\nagent = \"mixed\"\n[[episode]]\nagent = \"random\"\n";

    fn study(dir: &Path) -> (Driven, Rc<RefCell<Vec<String>>>) {
        let log = Rc::new(RefCell::new(Vec::new()));
        let protocol = Protocol::parse(STUDY, Path::new(".")).unwrap();
        let path = Progress::path(dir, "p7");
        let starter = Starter { dir: dir.to_owned(), log: Rc::clone(&log) };
        (Driven::new(protocol, path, starter), log)
    }

    /// Runs the current episode to its end (a driven one waits for a first key).
    fn run_to_end(state: &mut Driven) {
        state.update(Action::Steer(Heading::North));
        for _ in 0..20 {
            state.update(Action::Tick(Duration::from_millis(100)));
        }
    }

    #[test]
    fn walks_through_practice_leases_episodes_and_the_summary() {
        let dir = tempfile::tempdir().unwrap();
        let (mut state, log) = study(dir.path());
        assert!(matches!(state.stage(), Stage::Instructions));
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        assert!(matches!(state.stage(), Stage::Practice(_)));
        run_to_end(&mut state);
        assert!(matches!(state.stage(), Stage::PracticeDone { .. }));
        state.update(Action::Confirm);
        state.update(Action::SelectNext);
        state.update(Action::SelectNext);
        assert!(matches!(state.stage(), Stage::Lease { episode: 0, selected: 1 }));
        state.update(Action::Confirm);
        run_to_end(&mut state);
        let Stage::Settled { entry } = state.stage() else { panic!("settled after the episode") };
        assert_eq!(entry.vehicle, "van");
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        run_to_end(&mut state);
        state.update(Action::Confirm);
        assert!(matches!(state.stage(), Stage::Summary));
        assert_eq!(state.progress().status, Status::Complete);
        assert_eq!(
            *log.borrow(),
            ["start p7-practice", "start p7-episode0-van", "start p7-episode1-bus"]
        );
        for name in ["p7-practice", "p7-episode0-van", "p7-episode1-bus"] {
            let session = Session::open(&dir.path().join(name)).unwrap();
            assert_eq!(session.meta.status, SessionStatus::Complete, "{name}");
            assert_eq!(session.step_count(), 12, "{name}");
        }
        let expected =
            12.0 + state.progress().episodes.iter().map(|d| d.points as f64 - 4.0).sum::<f64>();
        assert!((state.balance() - expected).abs() < 1e-9);
    }

    #[test]
    fn abort_keeps_the_session_and_a_new_run_resumes_at_the_next_episode() {
        let dir = tempfile::tempdir().unwrap();
        let (mut state, log) = study(dir.path());
        for _ in 0..2 {
            state.update(Action::Confirm);
        }
        run_to_end(&mut state);
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        run_to_end(&mut state);
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        state.update(Action::Steer(Heading::East));
        state.update(Action::Tick(Duration::from_millis(250)));
        state.update(Action::Quit);
        assert!(state.confirming_abort(), "quitting mid-episode asks first");
        state.update(Action::Decline);
        assert!(matches!(state.stage(), Stage::Watching { .. }));
        state.update(Action::Abort);
        state.update(Action::Confirm);
        assert!(matches!(state.stage(), Stage::Aborted));
        assert_eq!(log.borrow().last().map(String::as_str), Some("start p7-episode1-bus"));
        let aborted = Session::open(&dir.path().join("p7-episode1-bus")).unwrap();
        assert_eq!(aborted.meta.status, SessionStatus::Aborted);
        assert_eq!(state.progress().status, Status::Aborted);

        let (resumed, _) = study(dir.path());
        assert!(matches!(resumed.stage(), Stage::Lease { episode: 1, .. }));
        assert_eq!(resumed.progress().episodes.len(), 1);
        assert!((resumed.balance() - state.balance()).abs() < 1e-12);
    }

    #[test]
    fn as_a_view_the_study_leaves_the_help_to_the_application_and_is_done_when_left() {
        let dir = tempfile::tempdir().unwrap();
        let (mut state, _) = study(dir.path());
        let actions: Vec<Action> = View::keys(&*state).iter().map(|b| b.action).collect();
        assert_eq!(
            actions,
            [Action::Confirm, Action::Abort],
            "help and quit are the application's"
        );
        assert_eq!(View::update(&mut *state, Action::ToggleHelp), Outcome::Ignored);
        assert!(!View::is_done(&*state));
        assert_eq!(View::update(&mut *state, Action::Quit), Outcome::Used);
        assert!(View::is_done(&*state), "q between episodes leaves the study");
    }

    /// The step the running episode shows.
    fn shown_step(state: &StudyState) -> usize {
        let (Stage::Watching { run, .. } | Stage::Practice(run)) = state.stage() else {
            panic!("an episode runs")
        };
        let ShownSnapshot::Robotaxi(episode) = run.snapshot().episode else { panic!("Robotaxi") };
        episode.step
    }

    /// From the instructions through the practice drive, to its end.
    fn through_practice(state: &mut Driven) {
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        run_to_end(state);
    }

    #[test]
    fn the_episode_stands_still_under_the_abort_prompt_and_plays_on_when_declined() {
        let dir = tempfile::tempdir().unwrap();
        let (mut state, _) = study(dir.path());
        through_practice(&mut state);
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        state.update(Action::Tick(Duration::from_millis(250)));
        let before = shown_step(&state);
        assert!(before > 0);
        state.update(Action::Abort);
        for _ in 0..5 {
            state.update(Action::Tick(Duration::from_millis(100)));
        }
        assert_eq!(shown_step(&state), before, "the prompt pauses the episode");
        state.update(Action::Decline);
        state.update(Action::Tick(Duration::from_millis(250)));
        assert!(shown_step(&state) > before, "declining plays it on");
    }

    #[test]
    fn a_practice_stopped_in_its_tail_is_aborted_and_a_rerun_starts_at_the_instructions() {
        let dir = tempfile::tempdir().unwrap();
        let (mut state, _) = study(dir.path());
        assert_eq!(state.resumes_at(), Resume::Instructions);
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        state.update(Action::Steer(Heading::North));
        for _ in 0..12 {
            state.update(Action::Tick(Duration::from_millis(100)));
        }
        assert_eq!(shown_step(&state), 12, "every step shown, the tail still recording");
        assert!(matches!(state.stage(), Stage::Practice(_)));
        state.abort("stopped by a signal");
        let practice = Session::open(&dir.path().join("p7-practice")).unwrap();
        assert_eq!(practice.meta.status, SessionStatus::Aborted);
        assert_eq!(state.resumes_at(), Resume::Instructions);
        let (rerun, _) = study(dir.path());
        assert!(matches!(rerun.stage(), Stage::Instructions));
    }

    #[test]
    fn the_resume_point_follows_the_progress() {
        let dir = tempfile::tempdir().unwrap();
        let (mut state, _) = study(dir.path());
        through_practice(&mut state);
        assert_eq!(state.resumes_at(), Resume::Episode(0), "the practice was recorded");
        state.update(Action::Confirm);
        state.update(Action::Confirm);
        run_to_end(&mut state);
        assert_eq!(state.resumes_at(), Resume::Episode(1));
    }
}
