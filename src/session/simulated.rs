//! Cohorts of simulated persons, each watching a few episodes, written as ordinary
//! sessions marked simulated (population seed, difficulty, the person's parameters).
//!
//! Person `i` of `N` watches episodes `i, i+1, ..., i+K-1` of the episode list, taken
//! cyclically (`K` per person, default 3). With the paper's six watched episodes that
//! spreads the episodes evenly over the cohort while every person sees three, as in the
//! study; with a list of `K` episodes everyone sees all of them, in rotated order.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::error::SessionError;
use super::format::{ClockSetting, EndNote, ReactionOrigin, SessionMeta, Status};
use super::name;
use super::plan::ShownEpisode;
use super::recorder::{SessionParts, write_session};
use crate::reactions::observer::{Population, simulate};
use crate::robotaxi::EpisodeConfig;
use crate::robotaxi::episode::{Summary, observer_timeline, steady_step_times};
use crate::robotaxi::study_agent::study_episodes;
use crate::study::protocol::StudyAgent;

/// The reference episodes the paper's participants watched.
pub const PAPER_EPISODES: [u32; 6] = [2, 37, 41, 31, 30, 46];
/// Episodes per person in the paper's study.
pub const EPISODES_PER_PERSON: usize = 3;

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
                steps,
                openface: Some(csv.as_bytes()),
                annotations: Some(annotations),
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
