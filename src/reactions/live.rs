//! Live reaction sources: a CSV that OpenFace is still writing, standard input, an LSL
//! stream of OpenFace rows, or the simulated observer paced in real time.
//!
//! Each source reads on its own thread and sends [`LiveEvent`]s over a channel, so
//! [`LiveSource::poll`] never blocks; a [`Wakeup`] given to the source is called when
//! events wait after a poll, so that its consumer sleeps until rows come instead of
//! polling on a timer. Every line goes through the same parser as a
//! recorded file; a partial last line is held back until its line ending arrives, and
//! a bad line is reported and skipped. [`LiveStats`] turns the events into what an
//! experimenter watches: frames per second, time since the last frame, tracking rate.
//!
//! A followed file is watched (inotify, through `notify`; polling when that fails) and
//! checked at every read: its identity (device and inode), its size, and the last
//! [`CHECKED_TAIL`] bytes before the read offset, which must be what was read. A file
//! that fails any check was replaced or rewritten, however short the rewrite and
//! however late the reader looked. What follows is then told apart:
//! - OpenFace's `-aus` post-processing, which truncates the file and writes every row
//!   again with renormalised AU values (the same header, and a first row equal to the
//!   live one in every column but the AU columns): a [`LiveEvent::Rewrite`]; its bytes
//!   are never read as live rows, and are handed over whole as a
//!   [`LiveEvent::FinalFile`] when the follower stops or the file is replaced again;
//! - anything else (a new OpenFace run on the same path): a [`LiveEvent::Restarted`],
//!   and the new file is read from its start as a new segment. A header line in the
//!   middle of a stream (a new process writing into the same pipe) is a restart too.
//!
//! An LSL stream (an OpenFace bridge's outlet, `--lsl-openface`) has its channel labels
//! as the header line and each sample as the CSV line it stands for; a row arrives when
//! its outlet stamped it, put on this machine's clock by liblsl's `time_correction`, so
//! the session's clock offset is LSL's. Rows missing between two received (a gap in
//! `frame`) are counted as dropped.

use std::collections::VecDeque;
use std::fs::File;
use std::io::Read;
use std::os::unix::fs::{FileExt, FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::annotations::Annotations;
use super::error::{LineProblem, ReactionsError};
use super::observer::{Observer, Person};
use super::openface::{ChannelRows, Columns, CsvWriter, Frame, TornLine};
use crate::lsl::{Inlet, Lsl, LslError};
use crate::timeline::TimedEvent;
use crate::xdf::ChannelFormat;

/// How often a followed file is checked for new data when no change woke the reader.
pub const DEFAULT_POLL: Duration = Duration::from_millis(20);
/// How many bytes before the read offset of a followed file are checked, at every
/// read, to be the bytes that were read there.
pub const CHECKED_TAIL: usize = 64 * 1024;
/// How often (in observer seconds) the simulated source reports its annotations.
const ANNOTATIONS_EVERY_S: f64 = 1.0;
/// The span [`LiveStats`] measures rates over.
const RATE_WINDOW: Duration = Duration::from_secs(2);
/// How long an LSL source waits for its stream: to be found, to connect, for liblsl's
/// first measurement of the clocks.
pub const LSL_TIMEOUT: Duration = Duration::from_secs(10);
/// How often an LSL source measures the clocks and reports how it is doing.
const LSL_REPORT_EVERY: Duration = Duration::from_secs(1);
/// How long one pull from an LSL inlet waits, so that stopping is seen.
const LSL_PULL_WAIT: Duration = Duration::from_millis(20);

/// What a live source reports.
#[derive(Debug)]
#[expect(
    clippy::large_enum_variant,
    reason = "frames are nearly every event; boxing them would allocate per frame for nothing"
)]
pub enum LiveEvent {
    /// The followed file does not exist (yet): OpenFace has not created it.
    Missing { path: PathBuf },
    /// The header line was read (again, after the file was restarted).
    Header { line: String, arrived: Instant },
    /// A data line and the frame parsed from it; `line` is the text exactly as
    /// received, without its line ending, for recording.
    Frame { line: String, line_number: usize, frame: Frame, arrived: Instant },
    /// A line that could not be used; it is skipped.
    BadLine { line: String, error: ReactionsError, arrived: Instant },
    /// A new OpenFace run: the followed file was replaced by another, or a new header
    /// came in the middle of the stream. Reading starts over in a new segment.
    Restarted { arrived: Instant, cause: RestartCause },
    /// OpenFace began rewriting the followed file from its start (its `-aus`
    /// post-processing): the rows that follow are its final version of the rows
    /// already received, never new live rows.
    Rewrite { arrived: Instant },
    /// OpenFace's rewritten file, byte for byte, as it stood when the follower stopped
    /// (or when the file was replaced again).
    FinalFile(FinalFile),
    /// The input ended (standard input closed, or the simulation's duration passed);
    /// a final line cut off mid-row is reported and dropped.
    Ended { torn: Option<TornLine> },
    /// The source cannot go on (unreadable file, a header without a needed column).
    Failed(ReactionsError),
    /// The simulated observer's gestures so far, as an annotator would mark them (on
    /// the OpenFace clock); sent about once a second and when the simulation ends.
    Annotations(Annotations),
    /// An LSL source's clock correction and dropped rows so far.
    Lsl(LslSeen),
}

/// How an LSL stream of OpenFace rows is doing; reported about once a second.
#[derive(Debug, Clone, PartialEq)]
pub struct LslSeen {
    /// The stream's name.
    pub stream: String,
    /// Seconds to add to the outlet's stamps to put them on this machine's LSL clock
    /// (liblsl's `time_correction`); `None` until liblsl has measured it.
    pub correction_s: Option<f64>,
    /// Rows missing between rows received, by the gaps in their `frame` numbers.
    pub dropped: u64,
}

impl LslSeen {
    /// How it is named in the status.
    pub fn describe(&self) -> String {
        let clock = self.correction_s.map_or_else(
            || "clock offset not measured yet".to_owned(),
            |c| format!("clock offset {:+.3} ms (LSL time_correction)", c * 1000.0),
        );
        format!("LSL stream {}: {clock}, {} dropped", self.stream, self.dropped)
    }
}

/// Why the reaction stream started over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RestartCause {
    /// The followed file was truncated or replaced by one that is not a rewrite of it.
    Replaced,
    /// A header line arrived in the middle of the stream.
    NewHeader,
}

impl RestartCause {
    /// How a restart is named to users.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Replaced => "the file was replaced by a new OpenFace run",
            Self::NewHeader => "a new header arrived mid-stream (a new OpenFace run)",
        }
    }
}

/// OpenFace's final (post-processed) version of a live segment's file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FinalFile {
    /// The file's bytes, as OpenFace wrote them.
    pub bytes: Vec<u8>,
    /// Its data rows.
    pub rows: usize,
    /// The data lines received live in the segment it rewrites.
    pub live_rows: usize,
    /// Whether it ends with a line ending and has at least as many rows as were
    /// received live: a rewrite still under way is not complete.
    pub complete: bool,
}

/// How a live source tells its consumer that events are waiting: called on the
/// source's thread, once for the events sent since the consumer last polled.
#[derive(Clone)]
pub struct Wakeup(Arc<dyn Fn() + Send + Sync>);

impl Wakeup {
    pub fn new(wake: impl Fn() + Send + Sync + 'static) -> Self {
        Self(Arc::new(wake))
    }

    fn wake(&self) {
        (self.0)();
    }
}

impl std::fmt::Debug for Wakeup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Wakeup")
    }
}

/// Whether events were sent since the consumer last polled, and whom to wake when the
/// first of them is: one lock, so that a wakeup set late misses nothing.
#[derive(Debug, Default)]
struct Doorbell {
    rung: bool,
    wakeup: Option<Wakeup>,
}

impl Doorbell {
    fn lock(bell: &Mutex<Self>) -> std::sync::MutexGuard<'_, Self> {
        bell.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The source sent an event.
    fn ring(bell: &Mutex<Self>) {
        let mut bell = Self::lock(bell);
        if !std::mem::replace(&mut bell.rung, true) {
            if let Some(wakeup) = &bell.wakeup {
                wakeup.wake();
            }
        }
    }
}

/// A running live source; dropping it stops the reader.
#[derive(Debug)]
pub struct LiveSource {
    name: String,
    events: Receiver<LiveEvent>,
    stop: Arc<AtomicBool>,
    bell: Arc<Mutex<Doorbell>>,
    finished: bool,
}

impl LiveSource {
    /// Follows a CSV being written (as `FeatureExtraction -device 0 -of webcam.csv`
    /// writes it), waiting for the file to appear.
    pub fn follow(path: impl Into<PathBuf>) -> Self {
        Self::follow_every(path, DEFAULT_POLL)
    }

    /// [`Self::follow`] with a chosen polling interval.
    pub fn follow_every(path: impl Into<PathBuf>, poll: Duration) -> Self {
        let path = path.into();
        let name = path.display().to_string();
        Self::spawn(name, move |lines, stop| {
            follow_file(&path, poll, lines, &stop);
        })
    }

    /// Reads OpenFace lines from standard input.
    pub fn stdin() -> Self {
        Self::from_reader(std::io::stdin(), "<stdin>")
    }

    /// Reads OpenFace lines from any byte stream; `name` names it in errors.
    pub fn from_reader<R: Read + Send + 'static>(reader: R, name: &str) -> Self {
        Self::spawn(name.to_owned(), move |lines, stop| {
            read_stream(reader, lines, &stop);
        })
    }

    /// OpenFace rows from the LSL stream named `stream` (see [`lsl_openface_inlet`]),
    /// found within [`LSL_TIMEOUT`].
    pub fn lsl(lsl: Lsl, stream: String) -> Self {
        Self::spawn(lsl_source_name(&stream), move |lines, stop| {
            pull_lsl(&lsl, &stream, lines, &stop);
        })
    }

    /// The simulated observer in real time: `person` (session `session`) reacts to the
    /// events sent on `events` and frames are produced as the clock passes their time,
    /// through the same CSV text and parser as a camera's. Stops after `duration`, if
    /// given, or when dropped.
    pub fn simulated(
        person: &Person,
        session: u64,
        events: Receiver<TimedEvent>,
        duration: Option<Duration>,
    ) -> Self {
        let observer = Observer::new(person, session);
        let name = format!("<simulated person {}>", person.index);
        Self::spawn(name, move |lines, stop| {
            pace_observer(observer, &events, duration, lines, &stop);
        })
    }

    fn spawn<F>(name: String, body: F) -> Self
    where
        F: FnOnce(&mut LineReader, Arc<AtomicBool>) + Send + 'static,
    {
        let (sender, events) = channel();
        let stop = Arc::new(AtomicBool::new(false));
        let thread_stop = Arc::clone(&stop);
        let bell = Arc::new(Mutex::new(Doorbell::default()));
        let mut lines = LineReader::new(name.clone(), sender, Arc::clone(&bell));
        std::thread::spawn(move || body(&mut lines, thread_stop));
        Self { name, events, stop, bell, finished: false }
    }

    /// Calls `wakeup` whenever events wait that were sent after the last
    /// [`Self::poll`] (at once when some wait already).
    pub fn wake_with(&self, wakeup: Wakeup) {
        let mut bell = Doorbell::lock(&self.bell);
        if bell.rung {
            wakeup.wake();
        }
        bell.wakeup = Some(wakeup);
    }

    /// The source's name, as used in errors.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Everything reported since the last call; returns at once.
    pub fn poll(&mut self) -> Vec<LiveEvent> {
        // Before taking the events: one sent from now on rings again.
        Doorbell::lock(&self.bell).rung = false;
        let mut out = Vec::new();
        loop {
            match self.events.try_recv() {
                Ok(event) => out.push(event),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.finished = true;
                    break;
                }
            }
        }
        out
    }

    /// Whether the reader has stopped and everything it sent has been polled.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Stops the reader and returns what it still reports within `wait` (the
    /// simulated observer's last annotations, lines read meanwhile).
    pub fn close(self, wait: Duration) -> Vec<LiveEvent> {
        self.stop.store(true, Ordering::Relaxed);
        let deadline = Instant::now() + wait;
        let mut out = Vec::new();
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.events.recv_timeout(left) {
                Ok(event) => out.push(event),
                Err(_) => break,
            }
        }
        out
    }
}

impl Drop for LiveSource {
    fn drop(&mut self) {
        // Not joined: a thread blocked reading standard input cannot be woken.
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// Splits incoming bytes into lines, holds back the partial last one, parses each
/// complete line and sends what it found.
struct LineReader {
    name: String,
    sender: Sender<LiveEvent>,
    bell: Arc<Mutex<Doorbell>>,
    pending: Vec<u8>,
    columns: Option<Columns>,
    /// Lines seen so far (the header is line 1).
    line_number: usize,
    /// Frames sent since the header.
    frames: usize,
    /// The segment's header and first data line as received, to tell a rewrite of the
    /// file from a new run; and its data lines so far (bad ones included).
    header: Option<Vec<u8>>,
    first_row: Option<Vec<u8>>,
    rows: usize,
    mode: Mode,
    /// Set once the receiver is gone or the source failed.
    closed: bool,
}

/// What the bytes coming in are.
#[derive(Debug)]
enum Mode {
    /// Live rows.
    Live,
    /// The file was replaced or rewritten: its new bytes so far, until its header and
    /// first row tell a rewrite from a new run.
    Deciding(Vec<u8>),
    /// OpenFace's rewrite of the segment: its bytes so far.
    Rewrite(Vec<u8>),
}

impl LineReader {
    fn new(name: String, sender: Sender<LiveEvent>, bell: Arc<Mutex<Doorbell>>) -> Self {
        Self {
            name,
            sender,
            bell,
            pending: Vec::new(),
            columns: None,
            line_number: 0,
            frames: 0,
            header: None,
            first_row: None,
            rows: 0,
            mode: Mode::Live,
            closed: false,
        }
    }

    fn send(&mut self, event: LiveEvent) {
        if self.sender.send(event).is_err() {
            self.closed = true;
        } else {
            Doorbell::ring(&self.bell);
        }
    }

    /// Takes in newly arrived bytes.
    fn feed(&mut self, bytes: &[u8]) {
        match &mut self.mode {
            Mode::Live => self.feed_live(bytes),
            Mode::Rewrite(kept) => kept.extend_from_slice(bytes),
            Mode::Deciding(kept) => {
                kept.extend_from_slice(bytes);
                self.decide(false);
            }
        }
    }

    fn feed_live(&mut self, bytes: &[u8]) {
        self.pending.extend_from_slice(bytes);
        let Some(last_newline) = self.pending.iter().rposition(|&b| b == b'\n') else {
            return;
        };
        let rest = self.pending.split_off(last_newline + 1);
        let complete = std::mem::replace(&mut self.pending, rest);
        let lines = complete.strip_suffix(b"\n").unwrap_or(&complete);
        for line in lines.split(|&b| b == b'\n') {
            if self.closed {
                return;
            }
            self.line(line);
        }
    }

    /// Handles one complete line (its `\n` removed), arrived now.
    fn line(&mut self, bytes: &[u8]) {
        self.line_at(bytes, Instant::now());
    }

    /// Handles one complete line that arrived at `arrived`.
    fn line_at(&mut self, bytes: &[u8], arrived: Instant) {
        if bytes.trim_ascii().is_empty() {
            self.line_number += 1;
            return;
        }
        if self.columns.is_some() && is_header(bytes) {
            self.start_over();
            self.send(LiveEvent::Restarted { arrived, cause: RestartCause::NewHeader });
        }
        self.line_number += 1;
        // Kept as received, a CRLF's `\r` included: the recorded copy is the file.
        let text = String::from_utf8_lossy(bytes).into_owned();
        match &self.columns {
            None => match std::str::from_utf8(bytes).map_err(|_| ReactionsError::Malformed {
                file: self.name.clone(),
                line: self.line_number,
                problem: LineProblem::NotUtf8,
            }) {
                Ok(header) => match Columns::from_header(header, &self.name) {
                    Ok(columns) => {
                        self.columns = Some(columns);
                        self.header = Some(bytes.to_vec());
                        self.send(LiveEvent::Header { line: text, arrived });
                    }
                    Err(error) => self.fail(error),
                },
                Err(error) => self.fail(error),
            },
            Some(columns) => {
                self.rows += 1;
                if self.first_row.is_none() {
                    self.first_row = Some(bytes.to_vec());
                }
                let event = match columns.parse_bytes(bytes, self.line_number) {
                    Ok(frame) => {
                        self.frames += 1;
                        LiveEvent::Frame {
                            line: text,
                            line_number: self.line_number,
                            frame,
                            arrived,
                        }
                    }
                    Err(error) => LiveEvent::BadLine { line: text, error, arrived },
                };
                self.send(event);
            }
        }
    }

    fn fail(&mut self, error: ReactionsError) {
        self.send(LiveEvent::Failed(error));
        self.closed = true;
    }

    /// The input ended: a held-back partial line is either a complete last row
    /// without its line ending, or torn.
    fn end(&mut self) {
        let rest = std::mem::take(&mut self.pending);
        let mut torn = None;
        if !rest.trim_ascii().is_empty() && !self.closed {
            match &self.columns {
                Some(columns) => match columns.parse_bytes(&rest, self.line_number + 1) {
                    Ok(_) => self.line(&rest),
                    Err(ReactionsError::Malformed { file, line, problem }) => {
                        torn = Some(TornLine { file, line, rows_kept: self.frames, problem });
                    }
                    Err(error) => self.fail(error),
                },
                None => self.line(&rest),
            }
        }
        if !self.closed {
            self.send(LiveEvent::Ended { torn });
        }
    }

    /// Forgets the segment: what comes next is a new one.
    fn start_over(&mut self) {
        self.pending.clear();
        self.columns = None;
        self.line_number = 0;
        self.frames = 0;
        self.header = None;
        self.first_row = None;
        self.rows = 0;
        self.mode = Mode::Live;
    }

    /// The followed file was replaced or rewritten from its start: its bytes from now on
    /// are a rewrite or a new run, decided once its header and first row are in. A
    /// partial line held back from the old file is dropped with it (its whole version
    /// is in the rewrite).
    fn replaced(&mut self) {
        self.pending.clear();
        if let Mode::Rewrite(kept) = std::mem::replace(&mut self.mode, Mode::Live) {
            let final_file = self.final_file(kept);
            self.send(LiveEvent::FinalFile(final_file));
        }
        self.mode = Mode::Deciding(Vec::new());
    }

    /// Decides what the replacing bytes are, once it can tell or when `at_end` (the
    /// follower stops): a rewrite repeats the header, and its first row repeats the
    /// live first row in every column but the AU columns without being the same line.
    fn decide(&mut self, at_end: bool) {
        let Mode::Deciding(kept) = &self.mode else { return };
        let mut lines = kept.split(|&b| b == b'\n');
        let complete_lines = kept.split(|&b| b == b'\n').count() - 1;
        let header = lines.next().unwrap_or_default();
        let first = lines.next().unwrap_or_default();
        let same_header = self.header.as_deref().is_some_and(|h| trim_cr(h) == trim_cr(header));
        let nothing_to_compare = self.header.is_none() || self.first_row.is_none();
        let verdict = if nothing_to_compare || (complete_lines >= 1 && !same_header) {
            Some(false)
        } else if complete_lines >= 2 {
            let live = self.first_row.as_deref().unwrap_or_default();
            Some(rewrites_row(header, live, first))
        } else if at_end {
            // Only the header so far: a rewrite that had just begun, or nothing at all.
            Some(same_header && !kept.is_empty())
        } else {
            None
        };
        let Some(rewrite) = verdict else { return };
        let Mode::Deciding(kept) = std::mem::replace(&mut self.mode, Mode::Live) else {
            return;
        };
        if rewrite {
            self.mode = Mode::Rewrite(kept);
            self.send(LiveEvent::Rewrite { arrived: Instant::now() });
        } else {
            self.start_over();
            self.send(LiveEvent::Restarted {
                arrived: Instant::now(),
                cause: RestartCause::Replaced,
            });
            self.feed_live(&kept);
        }
    }

    /// The follower stops: what was being decided is decided, and a rewrite is handed
    /// over as it stands.
    fn stop_following(&mut self) {
        self.decide(true);
        if let Mode::Rewrite(kept) = std::mem::replace(&mut self.mode, Mode::Live) {
            let final_file = self.final_file(kept);
            self.send(LiveEvent::FinalFile(final_file));
        }
    }

    fn final_file(&self, bytes: Vec<u8>) -> FinalFile {
        let rows = bytes
            .split(|&b| b == b'\n')
            .skip(1)
            .filter(|line| !line.trim_ascii().is_empty())
            .count();
        let complete = bytes.ends_with(b"\n") && rows >= self.rows && rows > 0;
        FinalFile { bytes, rows, live_rows: self.rows, complete }
    }
}

/// Whether a line is an OpenFace header (its first field is `frame`, or `face` for
/// images) rather than a data row.
fn is_header(line: &[u8]) -> bool {
    let first = line.split(|&b| b == b',').next().unwrap_or_default();
    let first = first.strip_prefix("\u{feff}".as_bytes()).unwrap_or(first).trim_ascii();
    first == b"frame" || first == b"face"
}

fn trim_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// Whether `rewritten` is OpenFace's rewrite of the row `live` under `header`: the same
/// fields outside the AU columns (spaces aside), and not the same line.
fn rewrites_row(header: &[u8], live: &[u8], rewritten: &[u8]) -> bool {
    if trim_cr(live) == trim_cr(rewritten) {
        return false;
    }
    let names: Vec<&[u8]> = header.split(|&b| b == b',').map(<[u8]>::trim_ascii).collect();
    let live: Vec<&[u8]> = trim_cr(live).split(|&b| b == b',').map(<[u8]>::trim_ascii).collect();
    let rewritten: Vec<&[u8]> =
        trim_cr(rewritten).split(|&b| b == b',').map(<[u8]>::trim_ascii).collect();
    live.len() == names.len()
        && rewritten.len() == names.len()
        && names
            .iter()
            .zip(live.iter().zip(&rewritten))
            .all(|(name, (a, b))| name.starts_with(b"AU") || a == b)
}

/// Wakes the follower when the followed file's folder changes (inotify), or after the
/// polling interval when no watcher could be set up.
struct Wake {
    watcher: Option<(notify::RecommendedWatcher, Receiver<()>)>,
}

impl Wake {
    fn watch(path: &Path) -> Self {
        use notify::Watcher as _;
        let folder = match path.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent,
            _ => Path::new("."),
        };
        let (sender, changes) = channel();
        let watcher = notify::recommended_watcher(move |_: notify::Result<notify::Event>| {
            let _ = sender.send(());
        })
        .and_then(|mut watcher| {
            watcher.watch(folder, notify::RecursiveMode::NonRecursive).map(|()| watcher)
        });
        Self { watcher: watcher.ok().map(|w| (w, changes)) }
    }

    fn is_watching(&self) -> bool {
        self.watcher.is_some()
    }

    /// Waits for a change, at most `poll`.
    fn wait(&self, poll: Duration) {
        match &self.watcher {
            Some((_, changes)) => {
                let _ = changes.recv_timeout(poll);
                while changes.try_recv().is_ok() {}
            }
            None => std::thread::sleep(poll),
        }
    }
}

/// A followed regular file: where reading stands, and what was read just before.
struct Followed {
    file: File,
    identity: (u64, u64),
    position: u64,
    /// The last bytes read, up to [`CHECKED_TAIL`], ending at `position`.
    tail: Vec<u8>,
    /// Size and change time at the last check, to skip checks when nothing changed.
    seen: (u64, i64, i64),
}

/// What one look at a followed file found.
enum Look {
    Read(usize),
    Nothing,
    Replaced,
}

impl Followed {
    fn new(file: File, metadata: &std::fs::Metadata) -> Self {
        Self {
            file,
            identity: (metadata.dev(), metadata.ino()),
            position: 0,
            tail: Vec::new(),
            seen: (u64::MAX, 0, 0),
        }
    }

    /// Reads what was appended since the last look into `chunk`, after checking that
    /// the file at `path` is still this one and that the bytes before the offset are
    /// still those read.
    fn look(&mut self, path: &Path, chunk: &mut [u8]) -> std::io::Result<Look> {
        if let Ok(at_path) = std::fs::metadata(path) {
            if (at_path.dev(), at_path.ino()) != self.identity {
                return Ok(Look::Replaced);
            }
        }
        let metadata = self.file.metadata()?;
        if metadata.len() < self.position {
            return Ok(Look::Replaced);
        }
        let seen = (metadata.len(), metadata.mtime(), metadata.mtime_nsec());
        let n = match self.file.read_at(chunk, self.position) {
            Ok(n) => n,
            Err(error) if error.kind() == std::io::ErrorKind::Interrupted => 0,
            Err(error) => return Err(error),
        };
        if n == 0 && seen == self.seen {
            return Ok(Look::Nothing);
        }
        self.seen = seen;
        if !self.tail.is_empty() {
            let mut before = vec![0_u8; self.tail.len()];
            let from = self.position - self.tail.len() as u64;
            if self.file.read_exact_at(&mut before, from).is_err() || before != self.tail {
                return Ok(Look::Replaced);
            }
        }
        if n == 0 {
            return Ok(Look::Nothing);
        }
        self.position += n as u64;
        self.tail.extend_from_slice(&chunk[..n]);
        let excess = self.tail.len().saturating_sub(CHECKED_TAIL);
        self.tail.drain(..excess);
        Ok(Look::Read(n))
    }
}

fn follow_file(path: &Path, poll: Duration, lines: &mut LineReader, stop: &AtomicBool) {
    let mut wake = Wake::watch(path);
    let mut followed: Option<Followed> = None;
    let mut chunk = vec![0_u8; 1 << 16];
    let mut said_missing = false;
    let read_error = |source| ReactionsError::Read { path: path.to_owned(), source };
    while !stop.load(Ordering::Relaxed) && !lines.closed {
        let Some(open) = followed.as_mut() else {
            match File::open(path).and_then(|f| f.metadata().map(|m| (f, m))) {
                Ok((file, metadata)) if metadata.file_type().is_fifo() => {
                    // A pipe has no start to go back to: it is read as a stream.
                    read_stream(file, lines, stop);
                    return;
                }
                Ok((file, metadata)) => {
                    followed = Some(Followed::new(file, &metadata));
                    said_missing = false;
                    if !wake.is_watching() {
                        wake = Wake::watch(path);
                    }
                }
                Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
                    if !std::mem::replace(&mut said_missing, true) {
                        lines.send(LiveEvent::Missing { path: path.to_owned() });
                    }
                    wake.wait(poll);
                }
                Err(source) => lines.fail(read_error(source)),
            }
            continue;
        };
        match open.look(path, &mut chunk) {
            Ok(Look::Read(n)) => lines.feed(&chunk[..n]),
            Ok(Look::Nothing) => wake.wait(poll),
            Ok(Look::Replaced) => {
                lines.replaced();
                followed = None;
            }
            Err(source) => lines.fail(read_error(source)),
        }
    }
    // Stopping: what is in the file now is taken in before the last word.
    while let Some(open) = followed.as_mut() {
        if lines.closed {
            break;
        }
        match open.look(path, &mut chunk) {
            Ok(Look::Read(n)) => lines.feed(&chunk[..n]),
            Ok(Look::Replaced) => {
                lines.replaced();
                followed = File::open(path)
                    .and_then(|f| f.metadata().map(|m| (f, m)))
                    .ok()
                    .filter(|(_, m)| m.is_file())
                    .map(|(f, m)| Followed::new(f, &m));
            }
            Ok(Look::Nothing) | Err(_) => break,
        }
    }
    if !lines.closed {
        lines.stop_following();
    }
}

fn read_stream<R: Read>(mut reader: R, lines: &mut LineReader, stop: &AtomicBool) {
    let mut chunk = vec![0_u8; 1 << 16];
    while !stop.load(Ordering::Relaxed) && !lines.closed {
        match reader.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => lines.feed(&chunk[..n]),
            Err(error) if error.kind() == std::io::ErrorKind::Interrupted => {}
            Err(source) => {
                lines.fail(ReactionsError::Read { path: PathBuf::from(&lines.name), source });
                return;
            }
        }
    }
    lines.end();
}

/// How an LSL stream is named as a source of reactions (in errors, as a file is).
pub fn lsl_source_name(stream: &str) -> String {
    format!("LSL stream {stream}")
}

/// An inlet on the LSL stream `stream`, found within `timeout`, checked to be a source
/// of OpenFace rows: numbers, its channel labels OpenFace's column names, refused as a
/// CSV with that header would be. Its data does not flow yet ([`Inlet::open`]). Also
/// the header line its labels make.
pub fn lsl_openface_inlet(
    lsl: &Lsl,
    stream: &str,
    timeout: Duration,
) -> Result<(Inlet, String), ReactionsError> {
    let inlet = lsl.inlet(stream, timeout)?;
    if inlet.info().format == ChannelFormat::String {
        return Err(LslError::Stream {
            stream: stream.to_owned(),
            problem: "its channels are strings, not OpenFace's numbers".to_owned(),
        }
        .into());
    }
    let header = ChannelRows::header(&inlet.info().channel_labels());
    Columns::from_header(&header, &lsl_source_name(stream))?;
    Ok((inlet, header))
}

fn pull_lsl(lsl: &Lsl, stream: &str, lines: &mut LineReader, stop: &AtomicBool) {
    let opened = lsl_openface_inlet(lsl, stream, LSL_TIMEOUT).and_then(|(inlet, header)| {
        inlet.open(LSL_TIMEOUT)?;
        Ok((inlet, header))
    });
    let (inlet, header) = match opened {
        Ok(opened) => opened,
        Err(error) => return lines.fail(error),
    };
    lines.line_at(header.as_bytes(), Instant::now());
    let rows = ChannelRows { float32: inlet.info().format == ChannelFormat::Float32 };
    let frame_channel = inlet.info().channel_labels().iter().position(|l| *l == "frame");
    let mut seen = LslSeen { stream: stream.to_owned(), correction_s: None, dropped: 0 };
    let mut last_frame: Option<f64> = None;
    let mut next_report = Instant::now();
    let mut text = String::new();
    while !lines.closed {
        // Stopping: what the inlet holds already is taken in, then the source ends.
        let stopping = stop.load(Ordering::Relaxed);
        if !stopping && Instant::now() >= next_report {
            next_report = Instant::now() + LSL_REPORT_EVERY;
            // The first measurement takes liblsl a few exchanges with the outlet (rows
            // wait in the inlet meanwhile); later calls return its latest at once.
            if let Ok(correction) = inlet.time_correction(LSL_TIMEOUT) {
                seen.correction_s = Some(correction);
            }
            lines.send(LiveEvent::Lsl(seen.clone()));
        }
        match inlet.pull(if stopping { Duration::ZERO } else { LSL_PULL_WAIT }) {
            Ok(Some((stamp, values))) => {
                let frame = frame_channel.and_then(|c| values.get(c)).copied();
                if let (Some(frame), Some(last)) = (frame, last_frame) {
                    // Equal frames are several faces' rows, a smaller one a new run.
                    if frame > last + 1.0 {
                        seen.dropped += (frame - last - 1.0) as u64;
                    }
                }
                last_frame = frame;
                text.clear();
                rows.write_row(&mut text, &values);
                let arrived = instant_at(lsl, stamp + seen.correction_s.unwrap_or(0.0));
                lines.line_at(text.as_bytes(), arrived);
            }
            Ok(None) if stopping => break,
            Ok(None) => {}
            Err(error) => return lines.fail(error.into()),
        }
    }
    lines.send(LiveEvent::Lsl(seen));
}

/// The moment this machine's LSL clock read `stamp`.
fn instant_at(lsl: &Lsl, stamp: f64) -> Instant {
    let now = Instant::now();
    let age = lsl.local_clock() - stamp;
    let by = Duration::try_from_secs_f64(age.abs()).ok();
    let at = if age >= 0.0 { by.and_then(|d| now.checked_sub(d)) } else { by.map(|d| now + d) };
    at.unwrap_or(now)
}

fn pace_observer(
    mut observer: Observer,
    events: &Receiver<TimedEvent>,
    duration: Option<Duration>,
    lines: &mut LineReader,
    stop: &AtomicBool,
) {
    let start = Instant::now();
    let mut text = String::new();
    CsvWriter.write_header(&mut text);
    lines.feed(text.as_bytes());
    let end_s = duration.map_or(f64::INFINITY, |d| d.as_secs_f64());
    let mut next_marks_s = ANNOTATIONS_EVERY_S;
    while !stop.load(Ordering::Relaxed) && !lines.closed && observer.next_time() <= end_s {
        if observer.next_time() >= next_marks_s {
            next_marks_s += ANNOTATIONS_EVERY_S;
            lines.send(LiveEvent::Annotations(observer.annotations()));
        }
        let due = start + Duration::from_secs_f64(observer.next_time());
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait.min(Duration::from_millis(50)));
            continue;
        }
        while let Ok(event) = events.try_recv() {
            observer.observe(&event);
        }
        text.clear();
        CsvWriter.write_row(&mut text, &observer.next_frame());
        lines.feed(text.as_bytes());
    }
    lines.send(LiveEvent::Annotations(observer.annotations()));
    lines.end();
}

/// What an experimenter needs to see of a live source at a glance.
#[derive(Debug, Clone, Default)]
pub struct LiveStats {
    frames: u64,
    bad_lines: u64,
    last_frame: Option<Instant>,
    /// Arrival time and tracking success of the frames within the rate window.
    recent: VecDeque<(Instant, bool)>,
}

impl LiveStats {
    /// Counts one reported event.
    pub fn record(&mut self, event: &LiveEvent) {
        match event {
            LiveEvent::Frame { frame, arrived, .. } => {
                self.frames += 1;
                self.last_frame = Some(*arrived);
                self.recent.push_back((*arrived, frame.success));
                while self
                    .recent
                    .front()
                    .is_some_and(|(t, _)| arrived.saturating_duration_since(*t) > RATE_WINDOW)
                {
                    self.recent.pop_front();
                }
            }
            LiveEvent::BadLine { .. } => self.bad_lines += 1,
            _ => {}
        }
    }

    /// Frames received in all.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Lines skipped as unusable.
    pub fn bad_lines(&self) -> u64 {
        self.bad_lines
    }

    /// Time since the last frame arrived, `None` before the first.
    pub fn since_last_frame(&self, now: Instant) -> Option<Duration> {
        self.last_frame.map(|t| now.saturating_duration_since(t))
    }

    /// Frames per second over the last two seconds before `now`.
    pub fn fps(&self, now: Instant) -> f64 {
        let count = self.in_window(now).count();
        count as f64 / RATE_WINDOW.as_secs_f64()
    }

    /// Share of the last two seconds' frames in which the face was tracked, `None`
    /// when there were none.
    pub fn success_rate(&self, now: Instant) -> Option<f64> {
        let (total, tracked) = self
            .in_window(now)
            .fold((0_usize, 0_usize), |(n, k), &(_, ok)| (n + 1, k + usize::from(ok)));
        (total > 0).then(|| tracked as f64 / total as f64)
    }

    fn in_window(&self, now: Instant) -> impl Iterator<Item = &(Instant, bool)> {
        self.recent.iter().filter(move |(t, _)| now.saturating_duration_since(*t) <= RATE_WINDOW)
    }
}
