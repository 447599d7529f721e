//! `empathic eval priors` (Appx. I): MAP tau and KL(soft truth || belief) against
//! events, from each of the priors.

use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::shared::{BeliefArgs, ModelArgs, ReportArgs, open_run};
use crate::cli::console::{check_out_folder, say};
use crate::cli::numbers;
use crate::experiments::{
    self, PriorCurve, PriorSettings, TrainedRun, holdout_evidence, prior_curves, priors_report,
};
use crate::inference::UpdateRule;
use crate::mapping::dataset::Cohort;

/// Arguments of `empathic eval priors`.
#[derive(Debug, Args)]
pub struct PriorsArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub belief: BeliefArgs,
    /// lambda of the soft truth exp(lambda * tau(m)) / Z.
    #[arg(long, value_name = "L", default_value_t = 1.0)]
    pub lambda: f64,
    /// Repetitions of each prior's draws (the paper: 100).
    #[arg(long, value_name = "N", default_value_t = 100,
          value_parser = numbers::count(1_usize, 10_000))]
    pub repetitions: usize,
    /// Most events drawn per repetition [default: the whole pool].
    #[arg(long, value_name = "N", value_parser = numbers::count(1_usize, 1_000_000))]
    pub max_events: Option<usize>,
    #[command(flatten)]
    pub report: ReportArgs,
}

pub(super) fn run(args: &PriorsArgs) -> Result<ExitCode> {
    check_out_folder(&args.report.out)?;
    let rule = args.belief.rule()?;
    if !args.lambda.is_finite() {
        bail!("--lambda must be a finite number, got {}", args.lambda);
    }
    let (run, cohort, left_out) = open_run(&args.model)?;
    let (pool, settings, curves) = left_out.after(prior_study(args, rule, &run, &cohort))?;
    let data = cohort.provenance.statement();
    let report = priors_report(&curves, &settings, &data, pool)?;
    let path = report.write(&args.report.out)?;
    if args.report.json {
        let json = serde_json::json!({
            "curves": curves, "settings": settings, "beta": rule.beta(), "rule": rule.to_string(),
            "pool": pool, "simulated": cohort.provenance.simulated(), "data": data,
            "report": path,
        });
        say(&json.to_string());
    } else {
        eprintln!("{data}");
        for curve in &curves {
            if let Some(last) = curve.points.last() {
                say(&format!(
                    "{}: after {} events mean tau {:.3}, KL {:.3}",
                    curve.prior.name, last.events, last.mean_tau, last.mean_kl
                ));
            }
        }
        say(&format!("report: {}", path.display()));
    }
    Ok(ExitCode::SUCCESS)
}

/// The curves of every prior from the run's holdout evidence, with the pool's size and
/// the settings they were drawn with.
fn prior_study(
    args: &PriorsArgs,
    rule: UpdateRule,
    run: &TrainedRun,
    cohort: &Cohort,
) -> Result<(usize, PriorSettings, Vec<PriorCurve>)> {
    let evidence = holdout_evidence(&run.models, cohort).context("running the final models")?;
    let pool: Vec<experiments::Evidence> =
        evidence.iter().flat_map(|episode| episode.events.iter().copied()).collect();
    let settings = PriorSettings {
        rule,
        lambda: args.lambda,
        repetitions: args.repetitions,
        max_events: args.max_events.unwrap_or(pool.len()).min(pool.len()),
        seed: args.belief.seed,
    };
    let curves = prior_curves(&pool, &settings)?;
    Ok((pool.len(), settings, curves))
}
