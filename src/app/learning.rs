//! A live online-learning session: the belief-driven agent drives Robotaxi at the
//! study's pace while reactions stream in; every completed reaction window updates its
//! belief before the next step, and each step is recorded with the belief it was shown
//! under (the Robotaxi counterpart of [`super::recording::RecordingSession`] for stage 2).

use std::ops::Range;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::action::Action;
use super::capture::ReactionPlan;
use super::capture::{Capture, Captured, reaction_origin};
use super::episode::{EpisodeSnapshot, Playback};
use super::recording::{
    RecordingCore, RecordingRun, RecordingSnapshot, ShownSnapshot, session_base, step_period,
    unix_ms_now,
};
use crate::inference::{RANKING_COUNT, TRUE_RANKING, UpdateRule, map_preferring};
use crate::online::{BeliefUpdate, Learner, OnlineAgent, OnlineRun, OnlineStep};
use crate::reactions::trace::{PLOT_SPAN_S, Points, ReactionTrace};
use crate::robotaxi::{EpisodeConfig, ObjectKind, RewardMapping};
use crate::session::format::{
    BeliefUpdateLine, ClockSetting, EndNote, EpisodeOrigin, SessionMeta, Status, rfc3339, round_us,
};
use crate::session::outlets::Outlets;
use crate::session::plan::ShownEpisode;
use crate::session::{SessionError, name};

/// What a live learning session needs to start.
#[derive(Debug)]
pub struct LearningSetup {
    pub sessions_dir: PathBuf,
    /// The session's name; by default `<participant>-online-seed<S>`.
    pub name: Option<String>,
    pub participant: String,
    pub condition: String,
    pub notes: String,
    /// The fields of episode `seed` (`seeded_rngs(seed, 0)`).
    pub seed: u64,
    pub config: EpisodeConfig,
    pub steps_per_second: f64,
    pub reactions: ReactionPlan,
    /// The mapping and belief, ready to learn.
    pub learner: Learner,
    /// Where the mapping came from, as the session states it.
    pub model: String,
    /// Share of the agent's choices that sample the belief.
    pub sample_share: f64,
    /// How long reactions are still taken (and recorded) after the last step.
    pub tail: Duration,
    /// The LSL outlets the session is published on as it happens (`--lsl`).
    pub outlets: Option<Outlets>,
}

/// How a finished learning session turned out.
#[derive(Debug, Clone)]
pub struct LearningFinished {
    pub dir: PathBuf,
    pub status: Status,
    pub steps: usize,
    pub total: i64,
    pub frames: u64,
    /// What was left out of output of several faces.
    pub faces_note: Option<String>,
    /// The last step's line: the belief it was shown under, its entropy, MAP and tau.
    pub last: OnlineStep,
    /// Pickups taken into the belief, the tail's included.
    pub updates: usize,
    pub final_belief: [f64; 6],
    /// The entropy of the final belief, nats.
    pub final_entropy: f64,
    pub rule: UpdateRule,
}

impl LearningFinished {
    /// Where it was saved and how it went: its status, steps, return, frames, pickups
    /// learned from, and the last step's entropy and MAP ranking against the truth, the
    /// rankings named by their index.
    pub fn summary(&self) -> String {
        self.summary_naming(|ranking| ranking.to_string())
    }

    /// [`LearningFinished::summary`] with each ranking named by `name` (given its index).
    pub fn summary_naming(&self, name: impl Fn(usize) -> String) -> String {
        let last = &self.last;
        format!(
            "{}: {}, {} steps, return {:+}, {} reaction frames, {} learned from; at the last \
             step entropy {:.3}, MAP ranking {} (tau {:+.2} against the truth, ranking {})",
            self.dir.display(),
            self.status.name(),
            self.steps,
            self.total,
            self.frames,
            crate::report::counted(self.updates, "pickup", "pickups"),
            last.entropy,
            name(last.map),
            last.map_tau,
            name(TRUE_RANKING),
        )
    }
}

/// What the Live view draws of a learning session now.
#[derive(Debug, Clone)]
pub struct LearningSnapshot<'a> {
    /// The field, the session's name, the reaction source and the recording.
    pub live: RecordingSnapshot<'a>,
    /// The belief with every update that has arrived (the tail's included).
    pub belief: [f64; RANKING_COUNT],
    /// The most probable ranking; of rankings tied, the one the agent follows if it is
    /// one of them (see [`map_preferring`]).
    pub map: usize,
    /// The belief's entropy as each step was shown: `(session seconds, nats)`.
    pub entropy: Vec<(f64, f64)>,
    /// The latest pickup taken into the belief, with its window's class probabilities.
    pub latest: Option<BeliefUpdate>,
    /// Pickups taken into the belief so far.
    pub updates: usize,
    pub rule: UpdateRule,
    /// The reaction-clock span the AU and head-motion plots show, ending now.
    pub span: Range<f64>,
    pub aus: Vec<(&'static str, Points)>,
    /// Nod and shake energy.
    pub energy: [Points; 2],
    /// The session clock.
    pub elapsed_s: f64,
    /// Where the session is written.
    pub dir: &'a std::path::Path,
}

/// An online-learning episode being shown and recorded.
#[derive(Debug)]
pub struct LearningSession {
    title: String,
    run: OnlineRun,
    period: Duration,
    steps_per_second: f64,
    running: bool,
    since_step: Duration,
    core: RecordingCore,
    /// Restarts of the OpenFace output seen so far.
    restarts: usize,
    /// Pickups taken into the belief that were written.
    written: usize,
    /// The reactions of the last seconds, for the plots.
    trace: ReactionTrace,
    /// The OpenFace frame number of the latest row taken into the belief.
    latest_frame: Option<u64>,
}

impl LearningSession {
    /// Creates the session folder, starts the reaction source and shows the initial
    /// field; `start` is when the session clock reads 0, and the ticks must add up to
    /// the time since then.
    pub fn start(setup: LearningSetup, start: Instant) -> Result<Self, SessionError> {
        name::check("participant", &setup.participant)?;
        let period = step_period(setup.steps_per_second)?;
        let learning = format!(
            "{}; {:.0}% of choices sample the belief",
            setup.learner.belief().rule(),
            setup.sample_share * 100.0
        );
        let run = OnlineRun::new(
            OnlineAgent::Principled,
            setup.config,
            setup.seed,
            setup.sample_share,
            setup.learner,
            0.0,
        )
        .map_err(|error| SessionError::Invalid {
            file: setup.model.clone().into(),
            problem: crate::report::one_line(&error),
        })?;
        let shown = ShownEpisode {
            id: format!("online-seed{}", setup.seed),
            origin: EpisodeOrigin::Online {
                seed: setup.seed,
                steps: setup.config.steps,
                model: setup.model,
                learning,
            },
            recording: crate::robotaxi::Recording {
                step_limit: setup.config.steps,
                steps: run.blocks().to_vec(),
                statistics: Vec::new(),
                statistics_line: None,
            },
            actions: vec![None],
        };
        let base = session_base(setup.name.as_deref(), &setup.participant, &shown.id)?;
        let started_unix_ms = unix_ms_now();
        let meta = SessionMeta {
            condition: setup.condition,
            started_at: Some(rfc3339(started_unix_ms)),
            started_unix_ms: Some(started_unix_ms),
            steps_per_second: Some(setup.steps_per_second),
            notes: setup.notes,
            ..SessionMeta::new(
                &setup.participant,
                &shown,
                reaction_origin(&setup.reactions),
                ClockSetting::Estimated { segments: Vec::new() },
            )
        };
        let mut capture =
            Capture::start(&setup.sessions_dir, &base, meta, &setup.reactions, start)?;
        if let Some(outlets) = &setup.outlets {
            capture.publish(outlets, None);
        }
        if let Some(step) = run.timeline_step(0, Some(started_unix_ms)) {
            capture.recorder().step(&step)?;
        }
        capture.recorder().flush()?;
        let title = format!("{} · {} · learning online", setup.participant, shown.id);
        Ok(Self {
            title,
            run,
            period,
            steps_per_second: setup.steps_per_second,
            running: true,
            since_step: Duration::ZERO,
            core: RecordingCore::new(capture, setup.tail, started_unix_ms),
            restarts: 0,
            written: 0,
            trace: ReactionTrace::default(),
            latest_frame: None,
        })
    }

    fn tick(&mut self, elapsed: Duration) {
        self.core.elapsed += elapsed;
        // Frames first: a window completed by now re-plans the agent before it steps.
        self.take_reactions();
        if self.running && !self.core.capture.holding() {
            self.since_step += elapsed;
            while self.since_step >= self.period && !self.run.is_done() && self.failure().is_none()
            {
                self.since_step -= self.period;
                self.show_next();
            }
        }
        self.stop_on_failure();
    }

    fn take_reactions(&mut self) {
        let frames = self.core.capture.poll(self.core.elapsed.as_secs_f64());
        let restarts = self.source_status().restarts;
        if restarts != self.restarts {
            self.restarts = restarts;
            self.run.restart_reactions();
            self.trace = ReactionTrace::default();
        }
        if let Some(clock) = self.source_status().clock {
            self.run.set_clock_offset(clock.offset_s);
        }
        // The observer is OpenFace's first face; rows of anyone else in view are not theirs.
        for frame in frames.into_iter().filter(|frame| frame.face_id == 0) {
            let pooled = self.run.learner().pooled_frames().len();
            if let Err(error) = self.run.push_frame(&frame) {
                self.core.capture.record(Err(SessionError::Invalid {
                    file: self.core.capture.dir().to_owned(),
                    problem: format!(
                        "online learning stopped: {}",
                        crate::report::one_line(&error)
                    ),
                }));
                return;
            }
            let completed = self.run.learner().pooled_frames().get(pooled).cloned();
            self.latest_frame = Some(frame.frame);
            self.trace.push(frame, completed, PLOT_SPAN_S);
        }
        let now = self.core.elapsed.as_secs_f64();
        for update in self.run.updates().iter().skip(self.written) {
            let line = BeliefUpdateLine {
                step: update.step,
                t_s: round_us(now),
                probabilities: update.probabilities,
            };
            let written = self.core.capture.recorder().belief_update(&line);
            self.core.capture.record(written);
        }
        self.written = self.run.updates().len();
    }

    fn show_next(&mut self) {
        let t = self.core.elapsed.as_secs_f64();
        let Some(seen) = self.run.step(t) else { return };
        let index = self.run.blocks().len() - 1;
        if let Some(step) = self.run.timeline_step(index, Some(self.core.started_unix_ms)) {
            let written = self.core.capture.recorder().step(&step);
            self.core.capture.record(written);
        }
        for event in seen {
            self.core.capture.tell(event);
        }
        if self.run.is_done() {
            self.running = false;
            self.core.finish_showing();
        }
    }

    fn stop_on_failure(&mut self) {
        if self.failure().is_some() {
            self.running = false;
        }
    }

    /// The OpenFace frame number (`frame`) of the latest row taken into the belief: the
    /// belief and what is drawn from it hold every row up to it.
    pub fn latest_frame(&self) -> Option<u64> {
        self.latest_frame
    }

    /// Pickups taken into the belief so far: the updates it has had.
    pub fn updates(&self) -> usize {
        self.run.updates().len()
    }

    /// Whether the episode waits (paused by its key; reactions are still taken).
    pub fn is_paused(&self) -> bool {
        !self.running && !self.run.is_done()
    }

    /// The step on screen, with the belief it is shown under.
    pub fn current(&self) -> Option<&OnlineStep> {
        self.run.log().last()
    }

    /// What the Live view shows now.
    pub fn learning_snapshot(&self) -> LearningSnapshot<'_> {
        let belief = self.run.learner().belief();
        let probabilities = belief.probabilities();
        let elapsed_s = self.core.elapsed.as_secs_f64();
        // Now on the reaction clock: the session clock less the offset, once known.
        let now = match self.source_status().clock {
            Some(clock) => elapsed_s - clock.offset_s,
            None => self.trace.time_range().map_or(0.0, |(_, last)| last),
        };
        let span = now - PLOT_SPAN_S..now;
        LearningSnapshot {
            live: self.snapshot(),
            belief: probabilities,
            map: map_preferring(&probabilities, self.run.active_ranking()),
            entropy: self.run.log().iter().map(|step| (step.t_s, step.entropy)).collect(),
            latest: self.run.updates().last().copied(),
            updates: self.run.updates().len(),
            rule: belief.rule(),
            aus: self.trace.plotted_aus(&span),
            energy: self.trace.head_energy(span.clone()),
            span,
            elapsed_s,
            dir: self.core.capture.dir(),
        }
    }

    fn episode_snapshot(&self) -> EpisodeSnapshot<'_> {
        let blocks = self.run.blocks();
        // The run always holds the initial field.
        let block = &blocks[blocks.len() - 1];
        let rewards = self.core.capture.meta().rewards.unwrap_or(EpisodeConfig::STUDY.rewards);
        let taken = ObjectKind::ALL
            .into_iter()
            .find(|&k| block.reward != 0 && rewards.reward(k) == block.reward);
        let steps_per_second = self.steps_per_second;
        let playback = if self.run.is_done() {
            Playback::Finished
        } else if self.running {
            Playback::Playing { steps_per_second }
        } else {
            Playback::Paused { steps_per_second }
        };
        EpisodeSnapshot {
            title: &self.title,
            field: &block.field,
            step: blocks.len() - 1,
            last: self.last_block(),
            reward: block.reward,
            total: self.run.total(),
            taken,
            policy_target: Some(RewardMapping::RANKINGS[self.run.active_ranking()].favourite()),
            ranking: Some(self.run.active_ranking()),
            rewards,
            playback,
        }
    }

    fn last_block(&self) -> usize {
        self.core.capture.meta().step_limit as usize
    }

    /// Stops the source and finalises the session: `complete` when the whole episode
    /// was shown, else `aborted` with `reason`.
    pub fn finish(mut self, reason: &str) -> Result<LearningFinished, SessionError> {
        self.take_reactions();
        let status = if self.run.is_done() { Status::Complete } else { Status::Aborted };
        let steps = self.run.blocks().len() - 1;
        let total = self.run.total();
        let end = EndNote { reason: reason.to_owned(), steps, total };
        let last = self.run.log().last().cloned();
        let updates = self.run.updates().len();
        let belief = self.run.learner().belief();
        let (final_belief, final_entropy, rule) =
            (belief.probabilities(), belief.entropy(), belief.rule());
        let Captured { dir, frames, faces_note, .. } = self.core.capture.finish(status, end)?;
        Ok(LearningFinished {
            dir: dir.clone(),
            status,
            steps,
            total,
            frames,
            faces_note,
            last: last.ok_or_else(|| SessionError::Invalid {
                file: dir,
                problem: "the session logged no step".to_owned(),
            })?,
            updates,
            final_belief,
            final_entropy,
            rule,
        })
    }
}

impl RecordingRun for LearningSession {
    fn core(&self) -> &RecordingCore {
        &self.core
    }
    fn core_mut(&mut self) -> &mut RecordingCore {
        &mut self.core
    }
    fn act(&mut self, action: Action) {
        match action {
            Action::TogglePlay => {
                self.running = !self.running && !self.run.is_done() && self.failure().is_none();
            }
            Action::Tick(elapsed) => self.tick(elapsed),
            _ => {}
        }
    }
    fn shown(&self) -> ShownSnapshot<'_> {
        ShownSnapshot::Robotaxi(self.episode_snapshot())
    }
    fn position(&self) -> (usize, usize) {
        (self.run.blocks().len() - 1, self.last_block())
    }
    fn total(&self) -> i64 {
        self.run.total()
    }
}
