//! `--lsl`: the sessions a command records, published on LSL outlets as they happen;
//! `--lsl-openface`: their reactions taken from an LSL stream of OpenFace rows.

use std::time::Duration;

use anyhow::{Context, Result};
use clap::Args;

use super::console::{say, warn};
use crate::app::capture::ReactionPlan;
use crate::lsl::Lsl;
use crate::reactions::live::{LSL_TIMEOUT, lsl_openface_inlet};
use crate::session::outlets::Outlets;
use crate::session::xdf::EVENTS_STREAM;

#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "Lab Streaming Layer")]
pub(super) struct LslArgs {
    /// Publish on LSL while recording, for LabRecorder: every event as a marker the moment
    /// it is shown (`empathic-events`, type Markers), and where the command learns online
    /// the belief and the mapping's class probabilities (`empathic-belief`,
    /// `empathic-mapping`). Needs liblsl: `pip install pylsl` brings it.
    #[arg(long)]
    pub(super) lsl: bool,
    /// With --lsl: wait up to S seconds for LabRecorder (or any inlet) to connect to
    /// `empathic-events` before recording starts.
    #[arg(long, value_name = "S", requires = "lsl", value_parser = parse_wait)]
    lsl_wait: Option<f64>,
}

/// `--lsl-openface NAME`, where a command takes OpenFace's rows.
#[derive(Debug, Clone, Default, Args)]
pub(super) struct LslOpenFaceArgs {
    /// Take OpenFace's rows from the LSL stream NAME (an OpenFace bridge's outlet whose
    /// channel labels are OpenFace's column names) instead of a file: found within 10 s
    /// on this machine or LSL's resolve scope, recorded into openface.csv as received,
    /// on the clock of LSL's time stamps. Needs liblsl: `pip install pylsl` brings it.
    #[arg(long, value_name = "NAME", conflicts_with_all = ["openface", "camera", "video"])]
    pub(super) lsl_openface: Option<String>,
}

impl LslOpenFaceArgs {
    /// The reactions `--lsl-openface` asks for, the rows of `face` used: liblsl loaded,
    /// the stream found and its channels checked, before anything is recorded.
    pub(super) fn plan(&self, face: u32) -> Result<Option<ReactionPlan>> {
        let Some(stream) = &self.lsl_openface else { return Ok(None) };
        let lsl = Lsl::load().context("--lsl-openface")?;
        lsl_openface_inlet(&lsl, stream, LSL_TIMEOUT)
            .with_context(|| format!("--lsl-openface {stream}"))?;
        Ok(Some(ReactionPlan::Lsl { lsl, stream: stream.clone(), face }))
    }
}

fn parse_wait(text: &str) -> Result<f64, String> {
    text.parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && (0.0..=3600.0).contains(s))
        .ok_or_else(|| format!("{text:?} is not a number of seconds from 0 to 3600"))
}

impl LslArgs {
    /// The outlets asked for, open for `participant`'s sessions (`learning`: with the
    /// belief's and the mapping's); with `--lsl-wait`, once a consumer came or the time
    /// ran out. Without liblsl this fails, before anything is recorded.
    pub(super) fn open(&self, participant: &str, learning: bool) -> Result<Option<Outlets>> {
        if !self.lsl {
            return Ok(None);
        }
        let lsl = Lsl::load().context("--lsl")?;
        let outlets =
            Outlets::open(&lsl, participant, learning).context("--lsl: opening the outlets")?;
        say(&format!(
            "LSL: publishing {} (liblsl {}.{} from {})",
            outlets.names().join(", "),
            lsl.version() / 100,
            lsl.version() % 100,
            lsl.path().display()
        ));
        if let Some(wait) = self.lsl_wait {
            say(&format!("LSL: waiting up to {wait} s for a consumer of {EVENTS_STREAM}"));
            if outlets.wait_for_consumer(Duration::from_secs_f64(wait)) {
                say("LSL: a consumer is connected");
            } else {
                warn(&format!(
                    "warning: LSL: no consumer of {EVENTS_STREAM} came; recording anyway"
                ));
            }
        }
        Ok(Some(outlets))
    }
}
