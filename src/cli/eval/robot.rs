//! `empathic eval robot` (H3): robot sorting trajectories ranked by the positivity of
//! the reactions to them, against their returns.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;

use crate::experiments::robot::{self, PAPER_P, PAPER_TAU, RobotEvaluation, Scorer, evaluate};
use crate::mapping::checkpoint::Checkpoint;
use crate::mapping::config::Target;
use crate::mapping::dataset::Provenance;
use crate::reactions::features::Stride;
use crate::session::SessionSet;

/// Arguments of `empathic eval robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// Session folders or sessions folders; their robot sorting sessions are scored.
    #[arg(long, value_name = "DIR", num_args = 1.., required = true)]
    sessions: Vec<PathBuf>,
    /// A `train` output folder (its final models, averaged), or one checkpoint file
    /// [default: the checkpoint bundled with empathic].
    #[arg(long, value_name = "RUN_DIR")]
    model: Option<PathBuf>,
    /// JSON on standard output instead of the Markdown report.
    #[arg(long)]
    json: bool,
    /// Also write the report and its JSON into this folder (created; files are never
    /// overwritten).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// The reference's live detector pooled at every row; imported checkpoints record no
/// stride, so theirs is assumed.
const REFERENCE_STRIDE: usize = 1;

/// The mappings that score, and how to name them in a report.
pub(crate) struct Models {
    pub checkpoints: Vec<Checkpoint>,
    pub stride: Stride,
    pub description: String,
}

impl Models {
    /// A run folder's final models, a checkpoint file, or the bundled checkpoint.
    pub fn load(model: Option<&Path>) -> Result<Self> {
        let Some(path) = model else {
            let checkpoint = Checkpoint::bundled()?;
            let stride = Stride::new(checkpoint.meta.feature_stride.unwrap_or(REFERENCE_STRIDE))?;
            return Ok(Self {
                checkpoints: vec![checkpoint],
                stride,
                description: format!(
                    "the checkpoint bundled with empathic ({}), trained on the bundled \
                     SIMULATED cohort by `{}`",
                    crate::mapping::checkpoint::BUNDLED_PATH,
                    crate::mapping::checkpoint::BUNDLED_COMMAND
                ),
            });
        };
        let files = if path.is_dir() { run_models(path)? } else { vec![path.to_owned()] };
        let checkpoints = files
            .iter()
            .map(|file| {
                Checkpoint::open(file).with_context(|| format!("loading {}", file.display()))
            })
            .collect::<Result<Vec<_>>>()?;
        let strides: Vec<usize> =
            checkpoints.iter().map(|c| c.meta.feature_stride.unwrap_or(REFERENCE_STRIDE)).collect();
        if strides.iter().any(|&s| s != strides[0]) {
            bail!("{}: its models were trained at different strides {strides:?}", path.display());
        }
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        Ok(Self {
            checkpoints,
            stride: Stride::new(strides[0])?,
            description: format!("{} model(s): {}", names.len(), names.join(", ")),
        })
    }
}

/// The final models `final_N.safetensors` of a `train` output folder, in order.
fn run_models(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| {
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            name.is_some_and(|n| n.starts_with("final_") && n.ends_with(".safetensors"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        bail!(
            "{} holds no final models (final_N.safetensors): give a finished `empathic train` \
             output folder or a checkpoint file",
            dir.display()
        );
    }
    Ok(files)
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
    let figures = if args.out.is_some() { robot::figures(&evaluation)? } else { Vec::new() };
    let markdown = markdown(&json, &figures);
    if let Some(out) = &args.out {
        write_report(out, &markdown, &json_text, &figures)?;
    }
    let text = if args.json { json_text } else { markdown };
    super::super::print_stdout("report", |out| out.write_all(text.as_bytes()))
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
        super::super::write_new_file(&out.join(name), svg.as_bytes())?;
    }
    super::super::write_new_file(&out.join("robot.md"), markdown.as_bytes())?;
    super::super::write_new_file(&out.join("robot.json"), json.as_bytes())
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
