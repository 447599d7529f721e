//! `empathic proxy-test`: the application opened on the proxy test of one session.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::args::ViewArgs;
use super::numbers;
use crate::app::proxy::ProxyTest;
use crate::app::view_id::ViewId;
use crate::experiments::Masking;
use crate::reactions::features::Stride;
use crate::session::Session;
use crate::session::format::Task;
use crate::session::name;

/// Arguments of `empathic proxy-test`.
#[derive(Debug, Args)]
pub struct ProxyTestArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// The Robotaxi session replayed, masked; the answer is appended to its proxy.jsonl
    /// (`eval proxy` scores it).
    session: PathBuf,
    /// The proxy's id [default: asked for on screen].
    #[arg(long, value_name = "ID")]
    proxy: Option<String>,
    /// Seed of the colours standing for the object types [default: drawn from the
    /// clock]; the colours are stored with the answer.
    #[arg(long, value_name = "S", value_parser = numbers::seed)]
    seed: Option<u64>,
}

pub fn run(args: &ProxyTestArgs) -> Result<ExitCode> {
    if let Some(proxy) = &args.proxy {
        name::check("proxy id", proxy)?;
    }
    let session = Session::open(&args.session)
        .with_context(|| format!("opening the session {}", args.session.display()))?;
    if session.meta.task != Task::Robotaxi {
        bail!("{}: the proxy test replays Robotaxi sessions", args.session.display());
    }
    let seed = args.seed.unwrap_or_else(super::app::clock_seed);
    let state =
        ProxyTest::new(&session, Masking::seeded(seed), args.proxy.clone(), true, Stride::DEFAULT)?;
    let mut app = super::app::start()?;
    app.views.proxy = state;
    let (_, ending) = super::app::open(app, ViewId::Proxy, &args.view)?;
    Ok(ending.exit_code())
}
