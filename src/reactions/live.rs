//! Live reaction sources: a CSV that OpenFace is still writing, standard input, or the
//! simulated observer paced in real time.
//!
//! Each source reads on its own thread and sends [`LiveEvent`]s over a channel, so
//! [`LiveSource::poll`] never blocks. Every line goes through the same parser as a
//! recorded file; a partial last line is held back until its line ending arrives, and
//! a bad line is reported and skipped. [`LiveStats`] turns the events into what an
//! experimenter watches: frames per second, time since the last frame, tracking rate.

use std::collections::VecDeque;
use std::fs::File;
use std::io::Read;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::time::{Duration, Instant};

use super::annotations::Annotations;
use super::error::{LineProblem, ReactionsError};
use super::observer::{Observer, Person};
use super::openface::{Columns, CsvWriter, Frame, TornLine};
use crate::timeline::TimedEvent;

/// How often a followed file is checked for new data.
pub const DEFAULT_POLL: Duration = Duration::from_millis(20);
/// How often (in observer seconds) the simulated source reports its annotations.
const ANNOTATIONS_EVERY_S: f64 = 1.0;
/// The span [`LiveStats`] measures rates over.
const RATE_WINDOW: Duration = Duration::from_secs(2);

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
    /// The followed file shrank (a new OpenFace run): reading starts over.
    Restarted { arrived: Instant },
    /// The input ended (standard input closed, or the simulation's duration passed);
    /// a final line cut off mid-row is reported and dropped.
    Ended { torn: Option<TornLine> },
    /// The source cannot go on (unreadable file, a header without a needed column).
    Failed(ReactionsError),
    /// The simulated observer's gestures so far, as an annotator would mark them (on
    /// the OpenFace clock); sent about once a second and when the simulation ends.
    Annotations(Annotations),
}

/// A running live source; dropping it stops the reader.
#[derive(Debug)]
pub struct LiveSource {
    name: String,
    events: Receiver<LiveEvent>,
    stop: Arc<AtomicBool>,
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
        let mut lines = LineReader::new(name.clone(), sender);
        std::thread::spawn(move || body(&mut lines, thread_stop));
        Self { name, events, stop, finished: false }
    }

    /// The source's name, as used in errors.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Everything reported since the last call; returns at once.
    pub fn poll(&mut self) -> Vec<LiveEvent> {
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
    pending: Vec<u8>,
    columns: Option<Columns>,
    /// Lines seen so far (the header is line 1).
    line_number: usize,
    /// Frames sent since the header.
    frames: usize,
    /// Set once the receiver is gone or the source failed.
    closed: bool,
}

impl LineReader {
    fn new(name: String, sender: Sender<LiveEvent>) -> Self {
        Self {
            name,
            sender,
            pending: Vec::new(),
            columns: None,
            line_number: 0,
            frames: 0,
            closed: false,
        }
    }

    fn send(&mut self, event: LiveEvent) {
        if self.sender.send(event).is_err() {
            self.closed = true;
        }
    }

    /// Takes in newly arrived bytes.
    fn feed(&mut self, bytes: &[u8]) {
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

    /// Handles one complete line (its `\n` removed).
    fn line(&mut self, bytes: &[u8]) {
        self.line_number += 1;
        let arrived = Instant::now();
        // Kept as received, a CRLF's `\r` included: the recorded copy is the file.
        let text = String::from_utf8_lossy(bytes).into_owned();
        if text.trim().is_empty() {
            return;
        }
        match &self.columns {
            None => match std::str::from_utf8(bytes).map_err(|_| ReactionsError::Malformed {
                file: self.name.clone(),
                line: self.line_number,
                problem: LineProblem::NotUtf8,
            }) {
                Ok(header) => match Columns::from_header(header, &self.name) {
                    Ok(columns) => {
                        self.columns = Some(columns);
                        self.send(LiveEvent::Header { line: text, arrived });
                    }
                    Err(error) => self.fail(error),
                },
                Err(error) => self.fail(error),
            },
            Some(columns) => {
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

    /// Forgets everything read: the file is being rewritten from its start.
    fn restart(&mut self) {
        self.pending.clear();
        self.columns = None;
        self.line_number = 0;
        self.frames = 0;
        self.send(LiveEvent::Restarted { arrived: Instant::now() });
    }
}

fn follow_file(path: &std::path::Path, poll: Duration, lines: &mut LineReader, stop: &AtomicBool) {
    let mut file: Option<File> = None;
    let mut position = 0_u64;
    let mut chunk = vec![0_u8; 1 << 16];
    let mut said_missing = false;
    while !stop.load(Ordering::Relaxed) && !lines.closed {
        let Some(open) = file.as_mut() else {
            match File::open(path) {
                Ok(opened) => {
                    file = Some(opened);
                    said_missing = false;
                }
                Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
                    if !std::mem::replace(&mut said_missing, true) {
                        lines.send(LiveEvent::Missing { path: path.to_owned() });
                    }
                    std::thread::sleep(poll);
                }
                Err(source) => lines.fail(ReactionsError::Read { path: path.to_owned(), source }),
            }
            continue;
        };
        match open.read(&mut chunk) {
            // Shorter on disk than what was read: truncated in place or replaced by a
            // new file (a new OpenFace run). Reopening the path covers both.
            Ok(0) if std::fs::metadata(path).is_ok_and(|m| m.len() < position) => {
                lines.restart();
                position = 0;
                file = None;
            }
            Ok(0) => std::thread::sleep(poll),
            Ok(n) => {
                position += n as u64;
                lines.feed(&chunk[..n]);
            }
            Err(error) if error.kind() == std::io::ErrorKind::Interrupted => {}
            Err(source) => lines.fail(ReactionsError::Read { path: path.to_owned(), source }),
        }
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
