//! `empathic eval robot` (H3): robot sorting trajectories ranked by the positivity of
//! the reactions to them, against their returns.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;

use crate::cli::checkpoints::Models;
use crate::cli::console::{check_out_folder, print_stdout, write_new_file};
use crate::experiments::robot::{self, PAPER_P, PAPER_TAU, RobotEvaluation, Scorer, evaluate};
use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::config::Target;
use crate::mapping::dataset::Provenance;
use crate::session::SessionSet;

/// Arguments of `empathic eval robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// Session folders or sessions folders; their robot sorting sessions are scored.
    #[arg(long, value_name = "DIR", num_args = 1.., required = true)]
    sessions: Vec<PathBuf>,
    /// A `train` output folder (its final models, averaged), or one checkpoint file
    /// [default: the checkpoint bundled with empathic].
    #[arg(long, value_name = "RUN|FILE")]
    model: Option<PathBuf>,
    /// Standard output as JSON instead of text (the Markdown report).
    #[arg(long)]
    json: bool,
    /// Folder for robot.md, robot.json and the figures (created; files are never
    /// overwritten).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
struct RobotJson<'a> {
    #[serde(flatten)]
    evaluation: &'a RobotEvaluation,
    model: &'a str,
    /// What the reactions are: simulated ones always say so.
    data_statement: String,
    data: &'a Provenance,
    paper: Paper,
}

#[derive(Debug, Serialize)]
struct Paper {
    tau: f64,
    p: f64,
}

pub fn run(args: &RobotArgs) -> Result<ExitCode> {
    check_out_folder(&args.out)?;
    let models = Models::load(args.model.as_deref())?;
    let set = SessionSet::open(&args.sessions)?;
    let nets = models.checkpoints.iter().map(Checkpoint::net).collect::<Result<Vec<_>, _>>()?;
    let scorer = Scorer { nets: &nets, stride: models.stride };
    let mut evaluation = evaluate(&scorer, &set.sessions)?;
    evaluation.skipped.extend(set.unusable.iter().map(|u| crate::report::one_line(&u.error)));
    let used = set
        .sessions
        .iter()
        .filter(|s| evaluation.sessions.iter().any(|scored| scored.session == s.meta.id))
        .map(crate::session::cohort::session_source)
        .collect();
    let data = Provenance::of(used, Target::Reward, None);
    let json = RobotJson {
        evaluation: &evaluation,
        model: &models.description,
        data_statement: data.statement(),
        data: &data,
        paper: Paper { tau: PAPER_TAU, p: PAPER_P },
    };
    let json_text = serde_json::to_string_pretty(&json)? + "\n";
    let figures = robot::figures(&evaluation)?;
    let markdown = markdown(&json, &figures);
    write_report(&args.out, &markdown, &json_text, &figures)?;
    let text = if args.json { json_text } else { markdown };
    print_stdout("report", |out| out.write_all(text.as_bytes()))
}

/// Writes `robot.md`, `robot.json` and the figures into `out`.
fn write_report(
    out: &Path,
    markdown: &str,
    json: &str,
    figures: &[(String, String)],
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    for (name, svg) in figures {
        write_new_file(&out.join(name), svg.as_bytes())?;
    }
    write_new_file(&out.join("robot.md"), markdown.as_bytes())?;
    write_new_file(&out.join("robot.json"), json.as_bytes())
}

/// The report; `figures` (file name, SVG) are linked from it, written beside it.
fn markdown(json: &RobotJson, figures: &[(String, String)]) -> String {
    let e = json.evaluation;
    let mut md = String::from("# H3: robot sorting trajectories ranked by reactions\n\n");
    let _ = writeln!(md, "- Data: {}", json.data_statement);
    let _ = writeln!(md, "- Model: {}", json.model);
    let _ = writeln!(
        md,
        "- Positivity of a pooled frame: the mapping's binary output P(+6) against \
         P(-1) + P(-5), for each frame anchoring a full window while the trajectory is \
         shown; a session's score is the mean over its frames, a trajectory's the mean \
         of its per-subject scores.\n"
    );
    md.push_str("## Cross-subject ranking\n\n| rank | trajectory | return | score | subjects |\n");
    md.push_str("|---:|---|---:|---:|---:|\n");
    for (rank, t) in e.trajectories.iter().enumerate() {
        let _ = writeln!(
            md,
            "| {} | {} | {:+} | {:.4} | {} |",
            rank + 1,
            t.name,
            t.total,
            t.score,
            t.subjects
        );
    }
    let method = if e.exact { "exact" } else { "normal approximation with tie corrections" };
    let _ = writeln!(
        md,
        "\nKendall's tau-b against the returns: **tau = {:.3}, p = {:.4}** (two-sided, {method}; \
         one-sided p = {:.4}). The paper (14 persons, 8 trajectories): tau = {}, p = {}.\n",
        e.tau, e.p, e.p_greater, json.paper.tau, json.paper.p
    );
    for (name, _) in figures {
        let _ = writeln!(md, "![{name}]({name})\n");
    }
    md.push_str("## Per-subject tau-b\n\n| subject | trajectories | tau |\n|---|---:|---:|\n");
    for s in &e.subjects {
        let tau = s.tau.map_or_else(|| "-".to_owned(), |t| format!("{t:.3}"));
        let _ = writeln!(md, "| {} | {} | {tau} |", s.id, s.trajectories.len());
    }
    if let Some(mean) = e.mean_subject_tau {
        let _ = writeln!(md, "\nMean per-subject tau: {mean:.3}.");
    }
    if !e.skipped.is_empty() {
        md.push_str("\n## Left out\n\n");
        for reason in &e.skipped {
            let _ = writeln!(md, "- {reason}");
        }
    }
    md
}
