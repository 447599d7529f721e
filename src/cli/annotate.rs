//! `empathic annotate`: the application opened on the Annotate view of one session.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use super::args::ViewArgs;

use crate::app::annotate::AnnotateState;
use crate::app::view_id::ViewId;
use crate::reactions::features::Stride;
use crate::session::Session;

/// Arguments of `empathic annotate`.
#[derive(Debug, Args)]
pub struct AnnotateArgs {
    #[command(flatten)]
    pub(super) view: ViewArgs,
    /// The session whose reaction stream is annotated; marks are saved to its
    /// annotations.json as they are made (those it has are loaded and kept).
    session: PathBuf,
}

pub fn run(args: &AnnotateArgs) -> Result<ExitCode> {
    let session = Session::open(&args.session)
        .with_context(|| format!("opening the session {}", args.session.display()))?;
    if session.frame_count() == 0 {
        bail!("{}: the session recorded no reactions to annotate", args.session.display());
    }
    let mut app = super::app::start()?;
    app.views.annotate = AnnotateState::new(&session, true, Stride::DEFAULT)?;
    let (_, ending) = super::app::open(app, ViewId::Annotate, &args.view)?;
    Ok(ending.exit_code())
}
