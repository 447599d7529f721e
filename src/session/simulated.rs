//! Cohorts of simulated persons, each watching a few episodes, written as ordinary
//! sessions marked simulated (population seed, difficulty, the person's parameters).
//!
//! Person `i` of `N` watches episodes `i, i+1, ..., i+K-1` of the episode list, taken
//! cyclically (`K` per person, default 3). With the paper's six watched episodes that
//! spreads the episodes evenly over the cohort while every person sees three, as in the
//! study; with a list of `K` episodes everyone sees all of them, in rotated order.
//!
//! Robot cohorts ([`generate_robot`]) follow the same rule over the trajectories: with
//! the eight built-in ones and seven per person, as in the study, person `i` skips
//! trajectory `i + 7` (cyclically).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::error::SessionError;
use super::format::{ClockSetting, EndNote, ReactionOrigin, SessionMeta, ShownSample, Status};
use super::name;
use super::plan::ShownEpisode;
use super::recorder::{ReactionFiles, SessionParts, SessionShown, write_session};
use crate::reactions::observer::{Population, check_simulation_size, simulate};
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::episode::{Summary, observer_timeline, steady_step_times};
use crate::robotaxi::study_agent::study_episodes;
use crate::sorting::{Table, Trajectory};
use crate::study::protocol::StudyAgent;
use crate::timeline::Timeline;

/// The reference episodes the paper's participants watched.
pub const PAPER_EPISODES: [u32; 6] = [2, 37, 41, 31, 30, 46];
/// Episodes per person in the paper's study.
pub const EPISODES_PER_PERSON: usize = 3;
/// Robot trajectories per person in the paper's study (of the eight).
pub const TRAJECTORIES_PER_PERSON: usize = 7;
/// The observer session number of a person's first robot trajectory: far from the
/// Robotaxi sessions' `0, 1, ...`, so the same person watching both gets fresh
/// randomness for each.
pub const ROBOT_SESSION_BASE: u64 = 1 << 32;

/// Which episodes the cohort watches.
#[derive(Debug, Clone, PartialEq)]
pub enum EpisodeChoice {
    /// Episodes `numbers` of the study's run, regenerated from the authors' seed.
    Study { numbers: Vec<u32> },
    /// Recordings `episode_<n>.record` in `recordings`.
    Recorded { numbers: Vec<u32>, recordings: PathBuf },
    /// `count` fresh episodes of the study agent, episode `e` from seed `seed + e`.
    Played { count: usize, seed: u64, steps: u32 },
}

/// A cohort to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct CohortSpec {
    pub subjects: usize,
    pub episodes: EpisodeChoice,
    pub per_person: usize,
    pub population: Population,
    pub steps_per_second: f64,
}

/// Which episodes (indices into the list) each person watches, in order.
pub fn assignment(subjects: usize, episodes: usize, per_person: usize) -> Vec<Vec<usize>> {
    (0..subjects)
        .map(|person| (0..per_person.min(episodes)).map(|j| (person + j) % episodes).collect())
        .collect()
}

/// Loads or plays the cohort's episodes.
pub fn episodes(choice: &EpisodeChoice) -> Result<Vec<ShownEpisode>, SessionError> {
    match choice {
        EpisodeChoice::Study { numbers } => {
            let count = numbers.iter().max().map_or(0, |&n| n as usize + 1);
            let run = study_episodes(count);
            Ok(numbers
                .iter()
                .map(|&n| ShownEpisode::study_run(n, run[n as usize].clone()))
                .collect())
        }
        EpisodeChoice::Recorded { numbers, recordings } => numbers
            .iter()
            .map(|n| ShownEpisode::load(&recordings.join(format!("episode_{n}.record"))))
            .collect(),
        EpisodeChoice::Played { count, seed, steps } => {
            let config = EpisodeConfig { steps: *steps, ..EpisodeConfig::STUDY };
            Ok((0..*count as u64)
                .map(|e| ShownEpisode::play(StudyAgent::Mixed, seed.wrapping_add(e), config))
                .collect())
        }
    }
}

/// Generates the cohort into the sessions folder `out`; returns the session folders in
/// the order written (person by person).
pub fn generate(spec: &CohortSpec, out: &Path) -> Result<Vec<PathBuf>, SessionError> {
    if !(spec.steps_per_second.is_finite() && spec.steps_per_second > 0.0) {
        return Err(SessionError::BadPace(spec.steps_per_second));
    }
    let shown = episodes(&spec.episodes)?;
    let plan = assignment(spec.subjects, shown.len(), spec.per_person);
    let jobs: Vec<(usize, usize, usize)> = plan
        .iter()
        .enumerate()
        .flat_map(|(person, list)| list.iter().enumerate().map(move |(j, &e)| (person, j, e)))
        .collect();
    let shown_s = |e: usize| (shown[e].recording.steps.len().saturating_sub(1)) as f64;
    check_simulation_size(jobs.iter().map(|&(_, _, e)| shown_s(e) / spec.steps_per_second))?;
    let sessions: Vec<(String, SessionMeta, Vec<_>, String, _)> = jobs
        .par_iter()
        .map(|&(index, slot, e)| {
            let episode = &shown[e];
            let person = spec.population.person(index);
            let times = steady_step_times(episode.recording.steps.len(), spec.steps_per_second);
            let timeline = observer_timeline(&episode.recording, &times);
            let simulation = simulate(&person, &timeline, slot as u64);
            let participant = format!("sim-{index:02}");
            let summary =
                Summary::of(&episode.recording, episode.recording.episode_config().rewards);
            let reactions = ReactionOrigin::Simulated {
                live: false,
                population_seed: spec.population.seed,
                difficulty: spec.population.difficulty,
                person: index,
                session: slot as u64,
                parameters: Box::new(person),
            };
            let meta = SessionMeta {
                steps_per_second: Some(spec.steps_per_second),
                status: Status::Complete,
                end: Some(EndNote {
                    reason: "generated by empathic simulate cohort".to_owned(),
                    steps: summary.steps,
                    total: summary.total,
                }),
                ..SessionMeta::new(
                    &participant,
                    episode,
                    reactions,
                    ClockSetting::Given { offset_s: 0.0 },
                )
            };
            let steps = episode.timeline_steps(&times, None);
            let base = name::derived(&[&participant, &episode.id]);
            (base, meta, steps, compact_csv(&simulation.csv), simulation.annotations)
        })
        .collect();
    sessions
        .iter()
        .map(|(base, meta, steps, csv, annotations)| {
            let parts = SessionParts {
                shown: SessionShown::Steps(steps),
                reactions: &[ReactionFiles::csv(csv.as_bytes())],
                annotations: Some(annotations),
                extra_files: &[],
            };
            write_session(out, base, meta.clone(), parts)
        })
        .collect()
}

/// A cohort of simulated persons watching robot sorting trajectories.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotCohortSpec {
    pub subjects: usize,
    /// The trajectories, each checked against `table`, with the file it was read from.
    pub trajectories: Vec<(Trajectory, String)>,
    pub table: Table,
    pub per_person: usize,
    pub population: Population,
    /// Seconds of reactions after the last sample, as a live recording keeps.
    pub tail_s: f64,
}

/// Generates the robot cohort into the sessions folder `out`: one robot sorting session
/// per person and trajectory watched (named `<participant>-<trajectory>`), shown at its
/// 40 Hz from session time 0; returns the session folders person by person.
pub fn generate_robot(spec: &RobotCohortSpec, out: &Path) -> Result<Vec<PathBuf>, SessionError> {
    if !(spec.tail_s.is_finite() && spec.tail_s >= 0.0) {
        return Err(SessionError::Invalid {
            file: out.to_owned(),
            problem: format!("the tail must be a non-negative number of seconds ({})", spec.tail_s),
        });
    }
    let plan = assignment(spec.subjects, spec.trajectories.len(), spec.per_person);
    let jobs: Vec<(usize, usize, usize)> = plan
        .iter()
        .enumerate()
        .flat_map(|(person, list)| list.iter().enumerate().map(move |(j, &e)| (person, j, e)))
        .collect();
    let shown_s = |e: usize| spec.trajectories[e].0.duration_s() + spec.tail_s;
    check_simulation_size(jobs.iter().map(|&(_, _, e)| shown_s(e)))?;
    let sessions: Vec<(String, SessionMeta, String, _)> = jobs
        .par_iter()
        .map(|&(index, slot, e)| {
            let (trajectory, file) = &spec.trajectories[e];
            let person = spec.population.person(index);
            let shown = trajectory.timeline(&spec.table);
            let timeline = Timeline { duration_s: shown.duration_s + spec.tail_s, ..shown };
            let session = ROBOT_SESSION_BASE + slot as u64;
            let simulation = simulate(&person, &timeline, session);
            let participant = format!("sim-{index:02}");
            let reactions = ReactionOrigin::Simulated {
                live: false,
                population_seed: spec.population.seed,
                difficulty: spec.population.difficulty,
                person: index,
                session,
                parameters: Box::new(person),
            };
            let meta = SessionMeta {
                status: Status::Complete,
                end: Some(EndNote {
                    reason: "generated by empathic simulate cohort".to_owned(),
                    steps: trajectory.samples.len(),
                    total: i64::from(trajectory.total_return()),
                }),
                ..SessionMeta::for_trajectory(
                    &participant,
                    trajectory,
                    file,
                    reactions,
                    ClockSetting::Given { offset_s: 0.0 },
                )
            };
            let base = name::derived(&[&participant, &trajectory.id]);
            (base, meta, compact_csv(&simulation.csv), simulation.annotations)
        })
        .collect();
    jobs.iter()
        .zip(&sessions)
        .map(|(&(_, _, e), (base, meta, csv, annotations))| {
            let (trajectory, _) = &spec.trajectories[e];
            let samples = ShownSample::steady(trajectory);
            let shown =
                SessionShown::Trajectory { samples: &samples, trajectory, table: &spec.table };
            let parts = SessionParts {
                shown,
                reactions: &[ReactionFiles::csv(csv.as_bytes())],
                annotations: Some(annotations),
                extra_files: &[],
            };
            write_session(out, base, meta.clone(), parts)
        })
        .collect()
}

/// An OpenFace CSV rewritten compactly: `,` between fields and no trailing zeros
/// (`0.00` becomes `0`, `604.0` becomes `604`). The values are exactly those OpenFace
/// printed, so every reader that finds columns by name reads the same numbers.
pub fn compact_csv(text: &str) -> String {
    let mut out = String::with_capacity(text.len() * 3 / 5);
    for line in text.lines() {
        for (i, field) in line.split(',').enumerate() {
            if i > 0 {
                out.push(',');
            }
            out.push_str(compact_number(field.trim_matches(' ')));
        }
        out.push('\n');
    }
    out
}

fn compact_number(field: &str) -> &str {
    if !field.contains('.') || !field.bytes().all(|b| b.is_ascii_digit() || b == b'.' || b == b'-')
    {
        return field;
    }
    field.trim_end_matches('0').trim_end_matches('.')
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::observer::Difficulty;
    use crate::reactions::openface::parse_csv;
    use crate::session::Session;

    #[test]
    fn the_default_assignment_spreads_six_episodes_three_per_person() {
        let plan = assignment(6, 6, 3);
        assert_eq!(plan[0], [0, 1, 2]);
        assert_eq!(plan[5], [5, 0, 1]);
        for e in 0..6 {
            assert_eq!(plan.iter().flatten().filter(|&&x| x == e).count(), 3);
        }
        assert_eq!(assignment(2, 3, 3), [[0, 1, 2], [1, 2, 0]]);
        assert_eq!(assignment(1, 2, 3), [[0, 1]]);
        assert!(assignment(3, 0, 3).iter().all(Vec::is_empty));
    }

    #[test]
    fn a_robot_cohort_is_sessions_of_persons_watching_trajectories() {
        let table = Table::standard();
        let trajectories: Vec<(Trajectory, String)> = crate::sorting::builtin::builtin()
            .unwrap()
            .into_iter()
            .take(3)
            .map(|t| {
                let file = format!("{}.csv", t.id);
                (t, file)
            })
            .collect();
        let spec = RobotCohortSpec {
            subjects: 2,
            trajectories: trajectories.clone(),
            table,
            per_person: 2,
            population: Population::new(4, Difficulty::Easy),
            tail_s: 1.5,
        };
        let dir = tempfile::tempdir().unwrap();
        let written = generate_robot(&spec, dir.path()).unwrap();
        assert_eq!(written.len(), 4);
        let opened: Vec<Session> = written.iter().map(|d| Session::open(d).unwrap()).collect();
        let watched: Vec<(&str, &str)> =
            opened.iter().map(|s| (s.meta.participant.as_str(), s.meta.episode.as_str())).collect();
        let ids: Vec<&str> = trajectories.iter().map(|(t, _)| t.id.as_str()).collect();
        assert_eq!(
            watched,
            [("sim-00", ids[0]), ("sim-00", ids[1]), ("sim-01", ids[1]), ("sim-01", ids[2])]
        );
        for (session, &(_, id)) in opened.iter().zip(&watched) {
            let (trajectory, _) = trajectories.iter().find(|(t, _)| t.id == id).unwrap();
            let sorting = session.sorting.as_ref().unwrap();
            assert_eq!(sorting.trajectory.to_csv(), trajectory.to_csv());
            assert_eq!(sorting.shown.len(), trajectory.samples.len());
            assert_eq!(sorting.total(), trajectory.total_return());
            assert!(session.meta.simulated);
            let rows = session.frame_count() as f64;
            let expected = (trajectory.duration_s() + 1.5) * 30.0;
            assert!((rows - expected).abs() <= 1.0, "{rows} rows, {expected} expected");
        }
        let first = Population::new(4, Difficulty::Easy).person(0);
        let again = simulate(
            &first,
            &Timeline {
                duration_s: trajectories[0].0.duration_s() + 1.5,
                ..trajectories[0].0.timeline(&Table::standard())
            },
            ROBOT_SESSION_BASE,
        );
        let csv = std::fs::read_to_string(written[0].join("openface.csv")).unwrap();
        assert_eq!(csv, compact_csv(&again.csv), "the person's own, reproducible reactions");
    }

    #[test]
    fn compact_csv_keeps_every_value() {
        let person = Population::new(3, Difficulty::PaperLike).person(1);
        let shown = ShownEpisode::play(
            StudyAgent::Mixed,
            1,
            EpisodeConfig { steps: 20, ..EpisodeConfig::STUDY },
        );
        let times = steady_step_times(shown.recording.steps.len(), 1.2);
        let simulation = simulate(&person, &observer_timeline(&shown.recording, &times), 0);
        let compact = compact_csv(&simulation.csv);
        assert!(
            compact.len() * 10 < simulation.csv.len() * 7,
            "{} vs {}",
            compact.len(),
            simulation.csv.len()
        );
        let a = parse_csv(simulation.csv.as_bytes(), "a").unwrap();
        let b = parse_csv(compact.as_bytes(), "b").unwrap();
        assert_eq!(a, b);
        assert_eq!(compact_number("0.00"), "0");
        assert_eq!(compact_number("604.0"), "604");
        assert_eq!(compact_number("-0.050"), "-0.05");
        assert_eq!(compact_number("10"), "10");
        assert_eq!(compact_number("AU01_r"), "AU01_r");
    }
}
