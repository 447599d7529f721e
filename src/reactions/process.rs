//! OpenFace's `FeatureExtraction` run as a child of a session: started with the flags
//! the features need, writing into the session folder, watched (what it prints, whether
//! it runs) and stopped when the session ends.
//!
//! A video (`-f`) ends by itself: OpenFace then rewrites its CSV (`-aus`) and exits, so
//! a session that has shown its episode waits for that, up to [`VIDEO_END_WAIT`]. A
//! camera (`-device`) runs until it is stopped: FeatureExtraction has no clean way to be
//! stopped but the `q` key of its tracking window, so it is sent SIGTERM and dies as it
//! is, without its last buffered rows and without a rewrite (the live rows the session
//! received are all there is). OpenFace runs in its own process group, so a signal to
//! the terminal's group (Ctrl-C, a closed terminal) reaches empathic only, which stops it.

use std::collections::VecDeque;
use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The name of OpenFace's own CSV in the session folder, as it leaves it.
pub const OUTPUT_FILE: &str = "openface-output.csv";
/// How long a session that has shown its episode waits for a video run to end by itself
/// (and rewrite its file) before it stops it.
pub const VIDEO_END_WAIT: Duration = Duration::from_secs(30);
/// How long a process sent SIGTERM gets before it is killed.
const TERM_WAIT: Duration = Duration::from_secs(2);
/// How many of its last output lines are kept, for the user.
const KEPT_LINES: usize = 8;
/// FeatureExtraction's flags for what the features read: AU presence and intensity
/// (`-aus`) and head pose (`-pose`).
pub const FEATURE_FLAGS: [&str; 2] = ["-aus", "-pose"];
/// Outputs the features do not read, asked for their length: OpenFace writes its CSV
/// through an 8 KB buffer, which rows of `-aus -pose` alone (about 250 bytes) fill once
/// a second, so reactions would arrive up to a second late, in bursts; with gaze and
/// the 2D landmarks a row is about 1.5 KB and rows arrive every few frames.
pub const LATENCY_FLAGS: [&str; 2] = ["-gaze", "-2Dfp"];

/// What OpenFace reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OpenFaceInput {
    /// A camera (`-device N`).
    Camera(u32),
    /// A video file (`-f FILE`).
    Video(PathBuf),
}

impl OpenFaceInput {
    pub fn describe(&self) -> String {
        match self {
            Self::Camera(n) => format!("camera {n}"),
            Self::Video(path) => format!("video {}", path.display()),
        }
    }
}

/// Which OpenFace to start, on what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OpenFaceLaunch {
    pub binary: PathBuf,
    pub input: OpenFaceInput,
}

/// What a session records of the OpenFace that produced its reactions.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenFaceRecord {
    pub path: String,
    /// The version line OpenFace printed, if it printed one (FeatureExtraction 2.2
    /// prints none: the SHA-256 then tells which binary it was).
    pub version: Option<String>,
    pub arguments: Vec<String>,
    pub sha256: String,
    /// What it read: `camera N` or `video FILE`.
    pub input: String,
    /// How it ended (`exited 0`, `stopped by SIGTERM`, ...), once it has.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ended: Option<String>,
}

/// Why OpenFace could not be started.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    #[error(
        "--openface {}: no such file (give the path of OpenFace's FeatureExtraction, e.g. \
         OpenFace/build/bin/FeatureExtraction)",
        .0.display()
    )]
    Missing(PathBuf),
    #[error(
        "--openface {}: not an executable file (give FeatureExtraction itself, or chmod +x it)",
        .0.display()
    )]
    NotExecutable(PathBuf),
    #[error("--video {}: no such file", .0.display())]
    NoVideo(PathBuf),
    #[error("--openface {}: cannot be read", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("--openface {}: cannot be started", path.display())]
    Spawn {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Where a running OpenFace stands, for the views and progress lines.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OpenFaceState {
    /// Loading its models, opening the input.
    Starting,
    /// Past "Starting tracking".
    Running,
    /// Ended: how, and its last output lines.
    Exited { how: String, last_lines: Vec<String> },
}

/// What the output readers collect.
#[derive(Debug, Default)]
struct Heard {
    version: Option<String>,
    tracking: bool,
    last_lines: VecDeque<String>,
}

/// An OpenFace child process.
#[derive(Debug)]
pub struct OpenFaceChild {
    child: Child,
    launch: OpenFaceLaunch,
    record: OpenFaceRecord,
    heard: Arc<Mutex<Heard>>,
    exited: Option<String>,
}

/// Checks that `launch` can run (the binary exists and is executable, the video exists)
/// and returns the binary's SHA-256.
pub fn check(launch: &OpenFaceLaunch) -> Result<String, ProcessError> {
    use std::os::unix::fs::PermissionsExt as _;
    let binary = &launch.binary;
    let metadata = std::fs::metadata(binary).map_err(|_| ProcessError::Missing(binary.clone()))?;
    if !metadata.is_file() || metadata.permissions().mode() & 0o111 == 0 {
        return Err(ProcessError::NotExecutable(binary.clone()));
    }
    if let OpenFaceInput::Video(video) = &launch.input {
        if !video.is_file() {
            return Err(ProcessError::NoVideo(video.clone()));
        }
    }
    sha256(binary)
}

fn sha256(path: &Path) -> Result<String, ProcessError> {
    let read_error = |source| ProcessError::Read { path: path.to_owned(), source };
    let mut file = std::fs::File::open(path).map_err(read_error)?;
    let mut hasher = Sha256::new();
    let mut chunk = vec![0_u8; 1 << 16];
    loop {
        let n = file.read(&mut chunk).map_err(read_error)?;
        if n == 0 {
            break;
        }
        hasher.update(&chunk[..n]);
    }
    Ok(hasher.finalize().iter().fold(String::with_capacity(64), |mut hex, b| {
        let _ = write!(hex, "{b:02x}");
        hex
    }))
}

/// The arguments FeatureExtraction is given: the input, the features' outputs, and its
/// CSV in `out_dir`.
pub fn arguments(input: &OpenFaceInput, out_dir: &Path) -> Vec<String> {
    let mut args = match input {
        OpenFaceInput::Camera(n) => vec!["-device".to_owned(), n.to_string()],
        OpenFaceInput::Video(path) => vec!["-f".to_owned(), absolute(path)],
    };
    args.extend(FEATURE_FLAGS.map(String::from));
    args.extend(LATENCY_FLAGS.map(String::from));
    args.extend(["-out_dir".to_owned(), absolute(out_dir)]);
    args.extend(["-of".to_owned(), OUTPUT_FILE.to_owned()]);
    args
}

/// `path` made absolute (as recorded, it means the same from any folder).
fn absolute(path: &Path) -> String {
    std::path::absolute(path).unwrap_or_else(|_| path.to_owned()).display().to_string()
}

impl OpenFaceChild {
    /// Starts `launch` writing [`OUTPUT_FILE`] into `out_dir`.
    pub fn start(launch: &OpenFaceLaunch, out_dir: &Path) -> Result<Self, ProcessError> {
        use std::os::unix::process::CommandExt as _;
        let sha256 = check(launch)?;
        let arguments = arguments(&launch.input, out_dir);
        let mut child = Command::new(&launch.binary)
            .args(&arguments)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn()
            .map_err(|source| ProcessError::Spawn { path: launch.binary.clone(), source })?;
        let heard = Arc::new(Mutex::new(Heard::default()));
        if let Some(out) = child.stdout.take() {
            listen(out, Arc::clone(&heard));
        }
        if let Some(err) = child.stderr.take() {
            listen(err, Arc::clone(&heard));
        }
        let record = OpenFaceRecord {
            path: absolute(&launch.binary),
            version: None,
            arguments,
            sha256,
            input: launch.input.describe(),
            ended: None,
        };
        Ok(Self { child, launch: launch.clone(), record, heard, exited: None })
    }

    /// Where OpenFace writes its CSV when started into `out_dir`.
    pub fn output(out_dir: &Path) -> PathBuf {
        out_dir.join(OUTPUT_FILE)
    }

    /// Whether it reads a video (which ends by itself) rather than a camera.
    pub fn reads_video(&self) -> bool {
        matches!(self.launch.input, OpenFaceInput::Video(_))
    }

    /// Where it stands now.
    pub fn state(&mut self) -> OpenFaceState {
        self.poll_exit();
        let tracking = self.heard.lock().unwrap_or_else(PoisonError::into_inner).tracking;
        match &self.exited {
            Some(how) => OpenFaceState::Exited { how: how.clone(), last_lines: self.last_lines() },
            None if tracking => OpenFaceState::Running,
            None => OpenFaceState::Starting,
        }
    }

    fn poll_exit(&mut self) {
        if self.exited.is_none() {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.exited = Some(describe_exit(status));
            }
        }
    }

    /// What the session records of it, as far as known.
    pub fn record(&self) -> OpenFaceRecord {
        let heard = self.heard.lock().unwrap_or_else(PoisonError::into_inner);
        OpenFaceRecord {
            version: heard.version.clone(),
            ended: self.exited.clone(),
            ..self.record.clone()
        }
    }

    /// Its last output lines.
    pub fn last_lines(&self) -> Vec<String> {
        let heard = self.heard.lock().unwrap_or_else(PoisonError::into_inner);
        heard.last_lines.iter().cloned().collect()
    }

    /// Stops it if it still runs: SIGTERM, then SIGKILL after [`TERM_WAIT`]. Returns how
    /// it ended.
    pub fn stop(&mut self) -> String {
        self.poll_exit();
        if self.exited.is_none() {
            let pid = rustix::process::Pid::from_child(&self.child);
            let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
            self.wait_for(TERM_WAIT);
        }
        if self.exited.is_none() {
            let _ = self.child.kill();
            self.exited = self.child.wait().ok().map(describe_exit);
        }
        self.exited.clone().unwrap_or_else(|| "did not stop".to_owned())
    }

    fn wait_for(&mut self, wait: Duration) {
        let deadline = Instant::now() + wait;
        while self.exited.is_none() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
            self.poll_exit();
        }
    }
}

impl Drop for OpenFaceChild {
    fn drop(&mut self) {
        self.poll_exit();
        if self.exited.is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Reads one of its output streams line by line into `heard`.
fn listen(stream: impl Read + Send + 'static, heard: Arc<Mutex<Heard>>) {
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines() {
            let Ok(line) = line else { break };
            let mut heard = heard.lock().unwrap_or_else(PoisonError::into_inner);
            if heard.version.is_none() && !heard.tracking && mentions_version(&line) {
                heard.version = Some(line.trim().to_owned());
            }
            if line.contains("Starting tracking") {
                heard.tracking = true;
            }
            if !line.trim().is_empty() {
                heard.last_lines.push_back(line);
                while heard.last_lines.len() > KEPT_LINES {
                    heard.last_lines.pop_front();
                }
            }
        }
    });
}

/// Whether a start-up line states a version ("... version 2.2.0", "OpenFace 2.2.0").
fn mentions_version(line: &str) -> bool {
    let lower = line.to_ascii_lowercase();
    let has_number = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .any(|word| word.split('.').filter(|p| !p.is_empty()).count() >= 2);
    has_number && (lower.contains("version") || lower.contains("openface "))
}

fn describe_exit(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt as _;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited {code}"),
        (None, Some(15)) => "stopped by SIGTERM".to_owned(),
        (None, Some(9)) => "killed (SIGKILL)".to_owned(),
        (None, Some(signal)) => format!("died of signal {signal}"),
        (None, None) => "ended".to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_lines_are_told_from_model_loading() {
        assert!(mentions_version("openface-double 0.1.0: a test double of OpenFace 2.2.0"));
        assert!(mentions_version("OpenFace 2.2.0"));
        assert!(!mentions_version(
            "Reading the PDM module from: ./model/pdms/In-the-wild_aligned_PDM_68.txt....Done"
        ));
        assert!(!mentions_version("Device or file opened"));
    }

    #[test]
    fn arguments_ask_for_what_the_features_need() {
        let args = arguments(&OpenFaceInput::Camera(1), Path::new("/s/p1"));
        assert_eq!(
            args,
            [
                "-device",
                "1",
                "-aus",
                "-pose",
                "-gaze",
                "-2Dfp",
                "-out_dir",
                "/s/p1",
                "-of",
                OUTPUT_FILE
            ]
        );
    }

    #[test]
    fn a_missing_or_unexecutable_binary_is_named() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let binary = dir.path().join("FeatureExtraction");
        let launch = OpenFaceLaunch { binary: binary.clone(), input: OpenFaceInput::Camera(0) };
        assert!(matches!(check(&launch), Err(ProcessError::Missing(_))));
        std::fs::write(&binary, "not a program").expect("written");
        let said = check(&launch).map_err(|e| e.to_string()).expect_err("not executable");
        assert!(said.contains("not an executable file"), "{said}");
    }
}
