//! H3, robot trajectory ranking (INFERENCE.md, SORTING.md): the reaction mapping trained
//! on Robotaxi scores robot sorting trajectories from the reactions of those who watched
//! them.
//!
//! Each pooled frame whose window is anchored while the trajectory is shown gets a
//! positivity score, the mapping's binary output `P(+6)` against `P(-1) + P(-5)`; a
//! session's score is the mean over those frames (and over the models given). Per
//! subject, the trajectories ranked by score are compared with their ranking by return
//! (Kendall's tau-b); across subjects each trajectory's score is the mean of its
//! per-subject scores, and the ranking of those means is tested against the returns
//! (the paper: 8 trajectories, tau = 0.70, p = 0.034).

use std::collections::BTreeMap;

use serde::Serialize;

use super::{ExperimentError, figure};
use crate::mapping::MappingError;
use crate::mapping::model::ReactionNet;
use crate::mapping::predict::predict;
use crate::reactions::features::Stride;
use crate::session::Session;
use crate::stats::{KendallTest, kendall_tau_b};

/// The paper's cross-subject result on its 8 trajectories (Sec. 6).
pub const PAPER_TAU: f64 = 0.70;
pub const PAPER_P: f64 = 0.034;

/// The reaction mappings that score the trajectories (a run's final models, or one).
#[derive(Debug)]
pub struct Scorer<'a> {
    pub nets: &'a [ReactionNet],
    /// The stride the models were trained at.
    pub stride: Stride,
}

/// One robot sorting session scored.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionScore {
    pub session: String,
    pub participant: String,
    pub trajectory: String,
    #[serde(rename = "return")]
    pub total: i32,
    /// Mean positivity over the frames anchored while the trajectory was shown.
    pub score: f64,
    /// `(seconds since the trajectory's first sample, positivity)` of each such frame,
    /// averaged over the models.
    pub positivity: Vec<(f64, f64)>,
}

/// One trajectory across subjects.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryScore {
    pub name: String,
    #[serde(rename = "return")]
    pub total: i32,
    /// The mean of the per-subject scores.
    pub score: f64,
    /// Subjects who watched it.
    pub subjects: usize,
}

/// One subject's ranking of the trajectories they watched.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubjectRanking {
    pub id: String,
    /// `(trajectory, return, score)`, by trajectory name.
    pub trajectories: Vec<(String, i32, f64)>,
    /// Kendall's tau-b of the scores against the returns; `None` when either ordering is
    /// all ties (a single trajectory, or returns all equal).
    pub tau: Option<f64>,
}

/// The whole evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotEvaluation {
    /// By cross-subject score, highest first.
    pub trajectories: Vec<TrajectoryScore>,
    /// Kendall's tau-b of the cross-subject scores against the returns and its
    /// independence test (two-sided, and one-sided for a positive association).
    pub tau: f64,
    pub p: f64,
    pub p_greater: f64,
    /// Whether the p-values come from the exact null distribution.
    pub exact: bool,
    pub subjects: Vec<SubjectRanking>,
    /// The mean of the subjects' taus that exist.
    pub mean_subject_tau: Option<f64>,
    pub sessions: Vec<SessionScore>,
    /// Sessions left out, each with why.
    pub skipped: Vec<String>,
}

/// The report's figures as (file name, SVG): each trajectory's cross-subject score
/// against its return (the H3 ranking), and the per-subject tau-b bars, highest first
/// (subjects whose tau is undefined are left out of the bars).
pub fn figures(evaluation: &RobotEvaluation) -> Result<Vec<(String, String)>, ExperimentError> {
    let points: Vec<(String, f64, f64)> = evaluation
        .trajectories
        .iter()
        .map(|t| (t.name.clone(), f64::from(t.total), t.score))
        .collect();
    let title = format!("Trajectory score against return (tau-b {:.2})", evaluation.tau);
    let ranking = figure::labelled_points(&title, "return", "mean positivity", &points)?;
    let mut taus: Vec<(&str, f64)> =
        evaluation.subjects.iter().filter_map(|s| Some((s.id.as_str(), s.tau?))).collect();
    taus.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(b.0)));
    let labels: Vec<String> = taus.iter().map(|(id, _)| (*id).to_owned()).collect();
    let values: Vec<f64> = taus.iter().map(|(_, tau)| *tau).collect();
    let bars = figure::bars("Kendall tau-b per subject", "tau-b", &labels, &values, (-1.0, 1.0))?;
    Ok(vec![(RANKING_FIGURE.to_owned(), ranking), (SUBJECTS_FIGURE.to_owned(), bars)])
}

/// The figures' file names in a report folder.
pub const RANKING_FIGURE: &str = "robot-ranking.svg";
pub const SUBJECTS_FIGURE: &str = "robot-subjects.svg";

/// Why the evaluation cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("no robot sorting session could be scored{}", reasons(.0))]
    NothingScored(Vec<String>),
    #[error(
        "the trajectories' returns and scores cannot be ranked against each other \
         ({trajectories} trajectories scored, returns {returns:?}): {source}"
    )]
    Unrankable {
        trajectories: usize,
        returns: Vec<i32>,
        #[source]
        source: crate::stats::StatsError,
    },
    #[error("trajectory {name} has return {first} in one session and {second} in another")]
    ReturnsDiffer { name: String, first: i32, second: i32 },
    #[error(transparent)]
    Mapping(#[from] MappingError),
}

fn reasons(skipped: &[String]) -> String {
    if skipped.is_empty() { String::new() } else { format!(": {}", skipped.join("; ")) }
}

impl Scorer<'_> {
    /// Scores one session; `Ok(Err(reason))` when it cannot be scored.
    pub fn score(&self, session: &Session) -> Result<Result<SessionScore, String>, MappingError> {
        let name = session.dir.display();
        let Some(sorting) = &session.sorting else {
            return Ok(Err(format!("{name}: not a robot sorting session")));
        };
        let (Some(first), Some(last)) = (sorting.shown.first(), sorting.shown.last()) else {
            return Ok(Err(format!("{name}: no sample was shown")));
        };
        let Some(offset) = session.offset_s() else {
            return Ok(Err(format!("{name}: its reactions cannot be placed in time")));
        };
        let (start, end) = (first.t_s - offset, last.t_s - offset);
        let frames = match session.pooled_frames(self.stride) {
            Ok(frames) => frames,
            Err(error) => return Ok(Err(format!("{name}: {}", crate::report::one_line(&error)))),
        };
        let mut sums: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
        for net in self.nets {
            let before = net.window().before;
            for (i, prediction) in predict(net, &frames)?.into_iter().enumerate() {
                let t = frames[before + i].timestamp;
                if (start..=end).contains(&t) {
                    let [minus5, minus1, plus6] = prediction.probabilities.map(f64::from);
                    let entry = sums.entry(before + i).or_default();
                    entry.0 += plus6 / (plus6 + minus1 + minus5);
                    entry.1 += 1;
                }
            }
        }
        if sums.is_empty() {
            return Ok(Err(format!(
                "{name}: no full reaction window is anchored while the trajectory is shown \
                 ({} pooled frames)",
                frames.len()
            )));
        }
        let positivity: Vec<(f64, f64)> = sums
            .into_iter()
            .map(|(index, (sum, n))| (frames[index].timestamp - start, sum / n as f64))
            .collect();
        let score = positivity.iter().map(|(_, p)| p).sum::<f64>() / positivity.len() as f64;
        Ok(Ok(SessionScore {
            session: session.meta.id.clone(),
            participant: session.meta.participant.clone(),
            trajectory: session.meta.episode.clone(),
            total: sorting.trajectory.total_return(),
            score,
            positivity,
        }))
    }
}

/// Scores every robot sorting session of `sessions` and ranks the trajectories, per
/// subject and across subjects. Sessions of other tasks are left out, saying so.
pub fn evaluate(scorer: &Scorer, sessions: &[Session]) -> Result<RobotEvaluation, RobotError> {
    let mut scored = Vec::new();
    let mut skipped = Vec::new();
    for session in sessions {
        match scorer.score(session)? {
            Ok(score) => scored.push(score),
            Err(reason) => skipped.push(reason),
        }
    }
    if scored.is_empty() {
        return Err(RobotError::NothingScored(skipped));
    }
    let returns = trajectory_returns(&scored)?;
    let subjects = subject_rankings(&scored, &returns);
    let trajectories = cross_subject(&subjects, &returns);
    let test = rank_test(&trajectories)?;
    let taus: Vec<f64> = subjects.iter().filter_map(|s| s.tau).collect();
    let mean_subject_tau = (!taus.is_empty()).then(|| taus.iter().sum::<f64>() / taus.len() as f64);
    Ok(RobotEvaluation {
        trajectories,
        tau: test.tau,
        p: test.p_two_sided,
        p_greater: test.p_greater,
        exact: test.exact,
        subjects,
        mean_subject_tau,
        sessions: scored,
        skipped,
    })
}

/// Each trajectory's return, by name; the same name must always have the same return.
fn trajectory_returns(scored: &[SessionScore]) -> Result<BTreeMap<String, i32>, RobotError> {
    let mut returns = BTreeMap::new();
    for score in scored {
        let first = *returns.entry(score.trajectory.clone()).or_insert(score.total);
        if first != score.total {
            return Err(RobotError::ReturnsDiffer {
                name: score.trajectory.clone(),
                first,
                second: score.total,
            });
        }
    }
    Ok(returns)
}

/// Per subject (in name order): the mean score of each trajectory they watched, and
/// the tau-b of those scores against the returns.
fn subject_rankings(
    scored: &[SessionScore],
    returns: &BTreeMap<String, i32>,
) -> Vec<SubjectRanking> {
    let mut by_subject: BTreeMap<&str, BTreeMap<&str, Vec<f64>>> = BTreeMap::new();
    for score in scored {
        by_subject
            .entry(&score.participant)
            .or_default()
            .entry(&score.trajectory)
            .or_default()
            .push(score.score);
    }
    by_subject
        .into_iter()
        .map(|(id, watched)| {
            let trajectories: Vec<(String, i32, f64)> = watched
                .into_iter()
                .map(|(name, scores)| {
                    let total = returns.get(name).copied().unwrap_or_default();
                    (name.to_owned(), total, mean(&scores))
                })
                .collect();
            let scores: Vec<f64> = trajectories.iter().map(|t| t.2).collect();
            let totals: Vec<f64> = trajectories.iter().map(|t| f64::from(t.1)).collect();
            let tau = kendall_tau_b(&scores, &totals).ok().map(|test| test.tau);
            SubjectRanking { id: id.to_owned(), trajectories, tau }
        })
        .collect()
}

/// Each trajectory's mean per-subject score, highest first (ties by name).
fn cross_subject(
    subjects: &[SubjectRanking],
    returns: &BTreeMap<String, i32>,
) -> Vec<TrajectoryScore> {
    let mut trajectories: Vec<TrajectoryScore> = returns
        .iter()
        .map(|(name, &total)| {
            let scores: Vec<f64> = subjects
                .iter()
                .filter_map(|s| s.trajectories.iter().find(|t| t.0 == *name).map(|t| t.2))
                .collect();
            TrajectoryScore {
                name: name.clone(),
                total,
                score: mean(&scores),
                subjects: scores.len(),
            }
        })
        .collect();
    trajectories.sort_by(|a, b| b.score.total_cmp(&a.score).then_with(|| a.name.cmp(&b.name)));
    trajectories
}

fn rank_test(trajectories: &[TrajectoryScore]) -> Result<KendallTest, RobotError> {
    let scores: Vec<f64> = trajectories.iter().map(|t| t.score).collect();
    let returns: Vec<i32> = trajectories.iter().map(|t| t.total).collect();
    let totals: Vec<f64> = returns.iter().map(|&r| f64::from(r)).collect();
    kendall_tau_b(&scores, &totals).map_err(|source| RobotError::Unrankable {
        trajectories: trajectories.len(),
        returns,
        source,
    })
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scored(participant: &str, trajectory: &str, total: i32, score: f64) -> SessionScore {
        SessionScore {
            session: format!("{participant}-{trajectory}"),
            participant: participant.to_owned(),
            trajectory: trajectory.to_owned(),
            total,
            score,
            positivity: vec![(0.0, score)],
        }
    }

    fn returns(scored: &[SessionScore]) -> BTreeMap<String, i32> {
        trajectory_returns(scored).unwrap()
    }

    #[test]
    fn subjects_rank_what_they_watched_and_the_means_rank_across_them() {
        // Worked by hand: subject a orders the three returns perfectly (tau 1); b has
        // one concordant pair of three (0 above -1) and two discordant: tau -1/3. The
        // means 0.6, 0.55, 0.25 follow the returns 2, 0, -1: tau 1.
        let sessions = [
            scored("a", "can", 2, 0.9),
            scored("a", "none", 0, 0.5),
            scored("a", "cup", -1, 0.1),
            scored("b", "can", 2, 0.3),
            scored("b", "none", 0, 0.6),
            scored("b", "cup", -1, 0.4),
        ];
        let returns = returns(&sessions);
        let subjects = subject_rankings(&sessions, &returns);
        assert_eq!(subjects.len(), 2);
        assert!((subjects[0].tau.unwrap() - 1.0).abs() < 1e-12);
        assert!((subjects[1].tau.unwrap() + 1.0 / 3.0).abs() < 1e-12);
        let trajectories = cross_subject(&subjects, &returns);
        let order: Vec<(&str, f64)> =
            trajectories.iter().map(|t| (t.name.as_str(), t.score)).collect();
        assert_eq!(order.len(), 3);
        for ((name, score), (want_name, want)) in
            order.iter().zip([("can", 0.6), ("none", 0.55), ("cup", 0.25)])
        {
            assert_eq!(*name, want_name);
            assert!((score - want).abs() < 1e-12, "{name}: {score}");
        }
        let test = rank_test(&trajectories).unwrap();
        assert!((test.tau - 1.0).abs() < 1e-12);
    }

    #[test]
    fn repeated_sessions_average_and_single_trajectories_have_no_tau() {
        let sessions = [
            scored("a", "can", 2, 0.8),
            scored("a", "can", 2, 0.4),
            scored("a", "cup", -1, 0.7),
            scored("b", "cup", -1, 0.2),
        ];
        let returns = returns(&sessions);
        let subjects = subject_rankings(&sessions, &returns);
        let a = &subjects[0].trajectories;
        assert_eq!(a.len(), 2);
        assert!((a[0].2 - 0.6).abs() < 1e-12, "the mean of its two sessions");
        assert!((subjects[0].tau.unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(subjects[1].tau, None, "one trajectory cannot be ranked");
        let trajectories = cross_subject(&subjects, &returns);
        let cup = trajectories.iter().find(|t| t.name == "cup").unwrap();
        assert_eq!(cup.subjects, 2);
        assert!((cup.score - 0.45).abs() < 1e-12);
    }

    #[test]
    fn one_name_with_two_returns_is_an_error() {
        let sessions = [scored("a", "can", 2, 0.8), scored("b", "can", 0, 0.4)];
        let error = trajectory_returns(&sessions).unwrap_err();
        assert_eq!(
            error.to_string(),
            "trajectory can has return 2 in one session and 0 in another"
        );
    }
}
