//! The experiments' reports: Markdown beside the SVG figures and CSV it links, written
//! into a folder without overwriting anything.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::figure::{self, Series};
use super::holdout::holdout_evidence;
use super::priors::{
    CurvePoint, PAPER_STATEMENT, PriorCurve, PriorSettings, curves_csv, recoveries, reported_counts,
};
use super::proxy::ProxyOutcome;
use super::ranking::RankingOutcome;
use super::ranking::rank_holdouts;
use super::{ExperimentError, TrainedRun};
use crate::inference::UpdateRule;
use crate::mapping::config::HyperParams;
use crate::mapping::dataset::Cohort;
use crate::stats::WilcoxonMethod;

/// The Markdown file of every report.
pub const REPORT_FILE: &str = "report.md";

/// A report ready to write: its Markdown and the files it links.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub markdown: String,
    /// (file name, contents).
    pub files: Vec<(String, String)>,
}

impl Report {
    /// Writes the files, then `report.md`, into `dir` (created if needed); a file already
    /// there is an error, never overwritten. Returns the report's path.
    pub fn write(&self, dir: &Path) -> Result<PathBuf, ExperimentError> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| ExperimentError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let names = self.files.iter().map(|(name, _)| name.as_str()).chain([REPORT_FILE]);
        if let Some(taken) = names.map(|name| dir.join(name)).find(|path| path.exists()) {
            return Err(ExperimentError::Run {
                path: taken,
                message: "a report is already here; reports are never overwritten: choose \
                          another --out"
                    .to_owned(),
            });
        }
        let contents = self.files.iter().map(|(name, text)| (name.as_str(), text.as_str()));
        for (name, text) in contents.chain([(REPORT_FILE, self.markdown.as_str())]) {
            let path = dir.join(name);
            let mut file = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
                .map_err(io(&path))?;
            file.write_all(text.as_bytes()).map_err(io(&path))?;
        }
        Ok(dir.join(REPORT_FILE))
    }
}

/// What `eval ranking` and `eval null` report (and print with `--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankingReport {
    #[serde(flatten)]
    pub outcome: RankingOutcome,
    /// The tempering exponent (`None` for the authors' online rule).
    pub beta: Option<f64>,
    pub rule: String,
    /// Of the MAP tie-breaks.
    pub seed: u64,
    /// Whether any reaction came from the simulated observer.
    pub simulated: bool,
    /// What the data is, in words.
    pub data: String,
    /// The inputs and loss terms the models were trained with (Appx. F.3 ablations).
    pub ablation: String,
    /// How the models were trained (schedule, early stopping).
    pub training: String,
    /// The training run evaluated.
    pub run: String,
    pub repetitions: usize,
    /// What the result means, where the experiment has a verdict (the null control).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub conclusion: Option<String>,
}

/// H1 on a trained run: its final models on each subject's holdout episode.
pub fn rank_run(
    run: &TrainedRun,
    cohort: &Cohort,
    rule: UpdateRule,
    seed: u64,
) -> Result<RankingReport, ExperimentError> {
    let evidence = holdout_evidence(&run.models, cohort)?;
    let outcome = rank_holdouts(&evidence, rule, seed)?;
    let hp = run.models.first().map(|model| &model.meta.hyper_params);
    Ok(RankingReport {
        outcome,
        beta: rule.beta(),
        rule: rule.to_string(),
        seed,
        simulated: cohort.provenance.simulated(),
        data: cohort.provenance.statement(),
        ablation: hp.map_or_else(String::new, HyperParams::ablation),
        training: hp.map_or_else(String::new, HyperParams::training_statement),
        run: run.dir.display().to_string(),
        repetitions: run.models.len(),
        conclusion: None,
    })
}

/// H1's report: per-subject tau bars (Fig. 5, sorted), tau against events.
pub fn ranking_report(report: &RankingReport, title: &str) -> Result<Report, ExperimentError> {
    let outcome = &report.outcome;
    let mut sorted: Vec<(&str, f64)> =
        outcome.subjects.iter().map(|s| (s.id.as_str(), s.tau)).collect();
    sorted.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(b.0)));
    let labels: Vec<String> = sorted.iter().map(|(id, _)| (*id).to_owned()).collect();
    let taus: Vec<f64> = sorted.iter().map(|(_, tau)| *tau).collect();
    let bars =
        figure::bars("Kendall tau per subject (holdout)", "tau", &labels, &taus, (-1.0, 1.0))?;
    let curve = Series {
        name: "mean tau".to_owned(),
        points: outcome.tau_by_events.iter().map(|p| (p.events as f64, p.mean_tau)).collect(),
    };
    let by_events = figure::lines("Tau against events used", "events", "mean tau", &[curve])?;
    let mut md = String::new();
    let _ = writeln!(md, "# {title}\n");
    if let Some(conclusion) = &report.conclusion {
        let _ = writeln!(md, "**{conclusion}**\n");
    }
    let _ = writeln!(md, "- Data: {}", report.data);
    let models = crate::report::counted(report.repetitions, "final model", "final models");
    let _ = writeln!(md, "- Models: {models} of `{}`", report.run);
    let _ = writeln!(md, "- Training: {}", report.training);
    let _ = writeln!(md, "- Ablation: {}", report.ablation);
    let _ =
        writeln!(md, "- Update rule: {} (MAP ties broken with seed {})", report.rule, report.seed);
    let _ =
        writeln!(md, "- Subjects: {}, mean tau {:.4}", outcome.subjects.len(), outcome.mean_tau);
    let _ =
        writeln!(md, "- Wilcoxon signed-rank, one-sided (tau > 0): {}\n", wilcoxon_text(outcome));
    if !outcome.without_events.is_empty() {
        let _ = writeln!(
            md,
            "Left out (holdout episode without events): {}\n",
            outcome.without_events.join(", ")
        );
    }
    let _ = writeln!(
        md,
        "![tau per subject](tau_per_subject.svg)\n\n![tau against events](tau_by_events.svg)\n"
    );
    let _ =
        writeln!(md, "| subject | tau (mean) | tau per repetition | events |\n|---|---|---|---|");
    for subject in &outcome.subjects {
        let taus: Vec<String> = subject.repetition_taus.iter().map(|t| format!("{t:.3}")).collect();
        let events: Vec<String> = subject.events.iter().map(ToString::to_string).collect();
        let _ = writeln!(
            md,
            "| {} | {:.4} | {} | {} |",
            subject.id,
            subject.tau,
            taus.join(", "),
            events.join(", ")
        );
    }
    Ok(Report {
        markdown: md,
        files: vec![
            ("tau_per_subject.svg".to_owned(), bars),
            ("tau_by_events.svg".to_owned(), by_events),
        ],
    })
}

fn wilcoxon_text(outcome: &RankingOutcome) -> String {
    match outcome.wilcoxon {
        None => "not computable (every tau is 0)".to_owned(),
        Some(test) => {
            let method = match test.method {
                WilcoxonMethod::Exact => "exact".to_owned(),
                WilcoxonMethod::Normal { z } => format!("normal approximation, z = {z:.3}"),
            };
            format!(
                "W+ = {}, p = {:.4} ({method}, {} zero taus)",
                test.statistic, test.p, test.zeros
            )
        }
    }
}

/// Appx. I's report: the curves as CSV and two figures.
pub fn priors_report(
    curves: &[PriorCurve],
    settings: &PriorSettings,
    data: &str,
    pool: usize,
) -> Result<Report, ExperimentError> {
    let series = |value: fn(&super::priors::CurvePoint) -> f64| -> Vec<Series> {
        curves
            .iter()
            .map(|curve| Series {
                name: curve.prior.name.clone(),
                points: curve.points.iter().map(|p| (p.events as f64, value(p))).collect(),
            })
            .collect()
    };
    let tau = figure::lines(
        "MAP tau against events, by prior",
        "events",
        "mean tau",
        &series(|p| p.mean_tau),
    )?;
    let kl = figure::lines(
        "KL(soft truth || belief) against events",
        "events",
        "mean KL (nats)",
        &series(|p| p.mean_kl),
    )?;
    let mut md = String::from("# Prior robustness (Appx. I)\n\n");
    let _ = writeln!(md, "- Data: {data}");
    let _ = writeln!(
        md,
        "- Pool: {pool} holdout events of every final model and subject, drawn without replacement"
    );
    let _ =
        writeln!(md, "- Update rule: {}; soft truth exp({} tau)/Z", settings.rule, settings.lambda);
    let _ = writeln!(
        md,
        "- {} repetitions, up to {} events each, seed {}\n",
        settings.repetitions, settings.max_events, settings.seed
    );
    let _ = writeln!(
        md,
        "![tau](prior_tau.svg)\n\n![KL](prior_kl.svg)\n\nCurves: [priors.csv](priors.csv)\n"
    );
    md.push_str(&priors_tables(curves));
    Ok(Report {
        markdown: md,
        files: vec![
            ("priors.csv".to_owned(), curves_csv(curves)),
            ("prior_tau.svg".to_owned(), tau),
            ("prior_kl.svg".to_owned(), kl),
        ],
    })
}

/// The prior curves read at [`reported_counts`] of events, MAP tau then KL, with when
/// each prior recovers and where its belief is closest to the soft truth; then how many
/// misleading priors recover beside what the paper states.
pub fn priors_tables(curves: &[PriorCurve]) -> String {
    let last = curves.iter().filter_map(|c| c.points.last()).map(|p| p.events).max();
    let counts = reported_counts(last.unwrap_or(0));
    let header: Vec<String> = counts.iter().map(ToString::to_string).collect();
    let mut md = String::new();
    for (what, value) in [
        ("mean MAP tau", (|p| p.mean_tau) as fn(&CurvePoint) -> f64),
        ("mean KL(soft truth || belief), nats", |p| p.mean_kl),
    ] {
        let _ = writeln!(
            md,
            "{what} after 0 to {} events:\n\n| prior | {} | recovered from |\n|---|{}---|",
            last.unwrap_or(0),
            header.join(" | "),
            "---|".repeat(counts.len())
        );
        for curve in curves {
            let cells: Vec<String> = counts
                .iter()
                .map(|&n| {
                    curve.at(n).map_or_else(|| "-".to_owned(), |p| format!("{:.3}", value(p)))
                })
                .collect();
            let recovered = curve
                .recovered_from()
                .map_or_else(|| "not by the end".to_owned(), |n| format!("{n} events"));
            let _ = writeln!(md, "| {} | {} | {recovered} |", curve.prior.name, cells.join(" | "));
        }
        md.push('\n');
    }
    for curve in curves {
        if let Some(closest) = curve.closest() {
            let _ = writeln!(
                md,
                "- {}: closest to the soft truth after {} events (KL {:.3})",
                curve.prior.name, closest.events, closest.mean_kl
            );
        }
    }
    let (recovered, misleading, hardest) = recoveries(curves);
    let hardest = hardest.map_or_else(|| "none".to_owned(), |c| c.prior.name.clone());
    let _ = writeln!(
        md,
        "\nRecovered means every repetition's MAP ranking is the true one from that count to \
         the end. {recovered} of the {misleading} misleading priors recover; the hardest to \
         recover from is {hardest}. The paper: {PAPER_STATEMENT}. KL falls while the belief \
         moves toward the truth and rises once it is surer of the true ranking than the soft \
         truth exp(lambda tau)/Z is (a certain belief is infinitely far from it), so a large KL \
         after many events is a confident belief, not a wrong one. The source of the paper \
         holds no image of its figure, so the counts above were chosen to span the curves."
    );
    md
}

/// The proxy test's report: mean tau per proxy.
pub fn proxy_report(outcome: &ProxyOutcome, sessions: usize) -> Report {
    let mut md = String::from("# Human proxy test (Sec. 5)\n\n");
    let _ = writeln!(
        md,
        "{} answers of {} proxies from {sessions} sessions; mean over proxies of their mean tau: {:.4} (the paper: 6 proxies, 0.209)\n",
        outcome.answers,
        outcome.proxies.len(),
        outcome.mean_tau
    );
    let _ = writeln!(md, "| proxy | answers | mean tau |\n|---|---|---|");
    for proxy in &outcome.proxies {
        let _ = writeln!(md, "| {} | {} | {:.4} |", proxy.proxy, proxy.taus.len(), proxy.mean_tau);
    }
    Report { markdown: md, files: Vec::new() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_are_written_once() {
        let dir = tempfile::tempdir().unwrap();
        let report = Report {
            markdown: "# r\n".to_owned(),
            files: vec![("a.csv".to_owned(), "x\n".to_owned())],
        };
        let path = report.write(dir.path()).unwrap();
        assert_eq!(std::fs::read_to_string(path).unwrap(), "# r\n");
        assert_eq!(std::fs::read_to_string(dir.path().join("a.csv")).unwrap(), "x\n");
        let err = report.write(dir.path()).unwrap_err().to_string();
        assert!(err.contains("a.csv") && err.contains("never overwritten"), "{err}");
    }

    #[test]
    fn the_prior_tables_read_the_curves_at_the_counts_and_say_what_the_paper_states() {
        use crate::experiments::holdout::Evidence;
        use crate::experiments::priors::prior_curves;
        use crate::robotaxi::field::ObjectKind;
        // Evidence for the truth at every event, weak enough that a prior of 0.9 on a
        // wrong ranking takes a few events to overturn.
        let pool: Vec<Evidence> = (0..30)
            .map(|i| match i % 3 {
                0 => Evidence { kind: ObjectKind::Passenger, probabilities: [0.3, 0.3, 0.4] },
                1 => Evidence { kind: ObjectKind::Roadblock, probabilities: [0.3, 0.4, 0.3] },
                _ => Evidence { kind: ObjectKind::ParkedCar, probabilities: [0.4, 0.3, 0.3] },
            })
            .collect();
        let settings = PriorSettings {
            rule: UpdateRule::BAYES,
            lambda: 1.0,
            repetitions: 3,
            max_events: 30,
            seed: 4,
        };
        let curves = prior_curves(&pool, &settings).unwrap();
        let md = priors_tables(&curves);
        assert!(md.contains("mean MAP tau after 0 to 30 events:\n\n| prior | 0 | 10 | 20 | 30 |"));
        assert!(md.contains("| P(worst) = 0.9 | -1.000 |"), "{md}");
        assert!(
            md.contains("| P(best) = 0.9 | 1.000 | 1.000 | 1.000 | 1.000 | 0 events |"),
            "{md}"
        );
        assert!(md.contains("mean KL(soft truth || belief), nats after 0 to 30 events"), "{md}");
        assert!(md.contains("closest to the soft truth after"), "{md}");
        assert!(
            md.contains("of the 6 misleading priors recover; the hardest to recover from is P(")
        );
        assert!(md.contains(PAPER_STATEMENT), "{md}");
    }
}
