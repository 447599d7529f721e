//! `empathic eval proxy` (Sec. 5's human proxies): Kendall tau of the stored
//! proxy.jsonl answers.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::shared::ReportArgs;
use crate::cli::console::{check_out_folder, say};
use crate::experiments::{proxy_report, score_proxies};
use crate::session::{Session, SessionSet};

/// Arguments of `empathic eval proxy`.
#[derive(Debug, Args)]
pub struct ProxyArgs {
    /// Sessions (or sessions folders) holding proxy.jsonl answers.
    #[arg(long, value_name = "DIR", required = true, num_args = 1..)]
    pub sessions: Vec<PathBuf>,
    #[command(flatten)]
    pub report: ReportArgs,
}

pub(super) fn run(args: &ProxyArgs) -> Result<ExitCode> {
    check_out_folder(&args.report.out)?;
    let set = SessionSet::open(&args.sessions).context("reading the sessions")?;
    for unusable in &set.unusable {
        eprintln!(
            "left out: {}: {}",
            unusable.dir.display(),
            crate::report::one_line(&unusable.error)
        );
    }
    let sessions: Vec<&Session> = set.sessions.iter().collect();
    let outcome = score_proxies(sessions.iter().flat_map(|s| &s.proxy_answers));
    if outcome.answers == 0 {
        bail!("none of the {} sessions holds proxy answers (proxy.jsonl)", sessions.len());
    }
    let path = proxy_report(&outcome, sessions.len()).write(&args.report.out)?;
    if args.report.json {
        say(&serde_json::json!({ "proxies": outcome.proxies, "mean_tau": outcome.mean_tau, "answers": outcome.answers, "report": path }).to_string());
    } else {
        for proxy in &outcome.proxies {
            say(&format!(
                "{}: {} answers, mean tau {:.3}",
                proxy.proxy,
                proxy.taus.len(),
                proxy.mean_tau
            ));
        }
        say(&format!("mean over proxies: {:.3}\nreport: {}", outcome.mean_tau, path.display()));
    }
    Ok(ExitCode::SUCCESS)
}
