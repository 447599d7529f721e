//! `empathic eval proxy` (Sec. 5's human proxies): Kendall tau of the stored
//! proxy.jsonl answers.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, anyhow};
use clap::Args;

use super::shared::ReportArgs;
use crate::cli::console::{LeftOut, check_out_folder, say};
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
    let left_out = LeftOut::new(
        set.unusable
            .iter()
            .map(|unusable| {
                let reason = crate::report::one_line(&unusable.error);
                format!("left out: {}: {reason}", unusable.dir.display())
            })
            .collect(),
    );
    let sessions: Vec<&Session> = set.sessions.iter().collect();
    let outcome = score_proxies(sessions.iter().flat_map(|s| &s.proxy_answers));
    if outcome.answers == 0 {
        let read = crate::report::counted(sessions.len(), "session", "sessions");
        let none = anyhow!("no proxy answers (proxy.jsonl) in the {read} read");
        return Err(left_out.under(none, Vec::new()));
    }
    left_out.say();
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
