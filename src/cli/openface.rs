//! OpenFace started by a command: `--openface FILE` (else `$EMPATHIC_OPENFACE`, or a
//! study's `[openface]` table) on `--camera N` or `--video FILE`, checked before
//! anything is recorded.

use std::path::PathBuf;

use anyhow::{Context as _, Result, bail};
use clap::Args;

use super::numbers;
use crate::reactions::process::{self, OpenFaceInput, OpenFaceLaunch};

/// The environment variable naming OpenFace's FeatureExtraction when `--openface` is
/// not given.
pub(super) const OPENFACE_VARIABLE: &str = "EMPATHIC_OPENFACE";

#[derive(Debug, Clone, Default, Args)]
pub(super) struct OpenFaceArgs {
    /// OpenFace's FeatureExtraction, started by empathic on --camera or --video (with
    /// -aus -pose, which the features read, and -gaze -2Dfp, which make rows arrive
    /// sooner), writing into the session folder, and stopped when the session ends
    /// [default: `$EMPATHIC_OPENFACE`].
    #[arg(long, value_name = "FILE")]
    pub(super) openface: Option<PathBuf>,
    /// Start OpenFace on camera N (its -device N; 0 is the first camera).
    #[arg(long, value_name = "N", conflicts_with = "video",
          value_parser = numbers::count(0_u32, 99))]
    pub(super) camera: Option<u32>,
    /// Start OpenFace on a video file (its -f FILE); the timeline is then the video's
    /// own time, its first frame placed when it arrives.
    #[arg(long, value_name = "FILE")]
    pub(super) video: Option<PathBuf>,
}

impl OpenFaceArgs {
    /// What to start, checked (the binary runs, the video exists); `None` when nothing
    /// is asked.
    pub(super) fn launch(&self) -> Result<Option<OpenFaceLaunch>> {
        let input = match (self.camera, &self.video) {
            (Some(n), _) => OpenFaceInput::Camera(n),
            (None, Some(video)) => OpenFaceInput::Video(video.clone()),
            (None, None) if self.openface.is_some() => bail!(
                "--openface: say what OpenFace reads, --camera N (0 is the first camera) or \
                 --video FILE"
            ),
            (None, None) => return Ok(None),
        };
        let binary = self
            .openface
            .clone()
            .or_else(|| std::env::var_os(OPENFACE_VARIABLE).map(PathBuf::from))
            .with_context(|| {
                format!(
                    "--camera and --video start OpenFace: give --openface \
                     PATH/TO/OpenFace/build/bin/FeatureExtraction, or set {OPENFACE_VARIABLE}"
                )
            })?;
        let launch = OpenFaceLaunch { binary, input };
        process::check(&launch)?;
        Ok(Some(launch))
    }
}
