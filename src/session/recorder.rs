//! Writing sessions: live, appending and syncing as it goes ([`Recorder`]), or whole
//! from parts known in advance ([`write_session`], for imports and simulated cohorts).
//!
//! Data files are only ever created new and appended to; `session.json` is the one file
//! rewritten, atomically (a temporary file renamed over it), when the session ends.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::clock;
use super::error::SessionError;
use super::format::{
    ANNOTATIONS_FILE, ARRIVALS_HEADER, Arrival, BeliefUpdateLine, CLOCK_FILE, ClockSample,
    ClockSetting, EndNote, LineKind, META_FILE, PROXY_FILE, ProxyAnswer, SessionMeta, ShownSample,
    Status, TABLE_FILE, TIMELINE_FILE, TRAJECTORY_FILE, TimelineStep, UPDATES_FILE, arrivals_file,
    openface_file, openface_final_file, round_us,
};
use super::name;
use super::outlets::Publisher;
use crate::reactions::annotations::Annotations;
use crate::reactions::process::OpenFaceRecord;
use crate::sorting::{Table, Trajectory};

/// Data is synced to disk at least this often while recording (as often as the disk
/// allows, when a sync takes longer).
pub const SYNC_INTERVAL: Duration = Duration::from_millis(500);

/// A session being recorded.
#[derive(Debug)]
pub struct Recorder {
    dir: PathBuf,
    meta: SessionMeta,
    timeline: Appender,
    clock: Appender,
    /// The reaction segment being written, created with its first line.
    segment: Option<Segment>,
    /// Segments begun so far.
    segments: usize,
    /// `(arrival, timestamp)` of every frame, per segment, for the final estimate.
    pairs: Vec<Vec<(f64, f64)>>,
    last_sync: Instant,
    syncer: Syncer,
    /// `updates.jsonl`, created with the first pickup taken into a belief.
    updates: Option<Appender>,
    /// Where the session is published live, when it is (`--lsl`).
    publisher: Option<Publisher>,
}

#[derive(Debug)]
struct Segment {
    csv: Appender,
    arrivals: Appender,
    lines: usize,
}

/// A data file opened for appending that was created new.
#[derive(Debug)]
struct Appender {
    path: PathBuf,
    out: BufWriter<File>,
    /// The same open file, for the [`Syncer`].
    synced: Arc<File>,
}

impl Appender {
    fn create(path: PathBuf) -> Result<Self, SessionError> {
        let file = create_new(&path)?;
        let synced = Arc::new(
            file.try_clone()
                .map_err(|source| SessionError::Write { path: path.clone(), source })?,
        );
        Ok(Self { path, out: BufWriter::new(file), synced })
    }

    fn to_sync(&self) -> (PathBuf, Arc<File>) {
        (self.path.clone(), Arc::clone(&self.synced))
    }

    fn write(&mut self, text: &[u8]) -> Result<(), SessionError> {
        self.out.write_all(text).map_err(|source| self.error(source))
    }

    fn flush(&mut self, sync: bool) -> Result<(), SessionError> {
        self.out.flush().map_err(|source| self.error(source))?;
        if sync {
            self.out.get_ref().sync_data().map_err(|source| self.error(source))?;
        }
        Ok(())
    }

    fn error(&self, source: std::io::Error) -> SessionError {
        SessionError::Write { path: self.path.clone(), source }
    }
}

/// Files to sync, with their paths for the error.
type SyncBatch = Vec<(PathBuf, Arc<File>)>;

/// Syncs a session's data files to disk on a thread of its own, so that waiting for the
/// disk (tens of milliseconds on a busy machine) never holds up the loop that records,
/// and with it the belief and the screen. One batch syncs while at most one waits; the
/// first failure is kept for the next flush to report.
#[derive(Debug)]
struct Syncer {
    batches: SyncSender<SyncBatch>,
    failure: Arc<Mutex<Option<SessionError>>>,
}

impl Syncer {
    fn spawn(dir: &Path) -> Result<Self, SessionError> {
        let (batches, to_sync) = sync_channel::<SyncBatch>(1);
        let failure = Arc::new(Mutex::new(None));
        let failed = Arc::clone(&failure);
        std::thread::Builder::new()
            .name("session sync".to_owned())
            .spawn(move || {
                for batch in to_sync {
                    for (path, file) in batch {
                        if let Err(source) = file.sync_data() {
                            let mut failed = failed.lock().unwrap_or_else(PoisonError::into_inner);
                            failed.get_or_insert(SessionError::Write { path, source });
                        }
                    }
                }
            })
            .map_err(|source| SessionError::Write { path: dir.to_owned(), source })?;
        Ok(Self { batches, failure })
    }

    /// Hands `batch` over to be synced; false when the previous one still waits.
    fn sync(&self, batch: SyncBatch) -> bool {
        !matches!(self.batches.try_send(batch), Err(TrySendError::Full(_)))
    }

    /// The first sync that failed, once.
    fn failure(&self) -> Option<SessionError> {
        self.failure.lock().unwrap_or_else(PoisonError::into_inner).take()
    }
}

impl Recorder {
    /// Starts a session named `base` (or `base-2`, ... when taken) inside the sessions
    /// folder `parent`, with `meta` as its metadata (`id` and `status` are set here).
    pub fn create(parent: &Path, base: &str, mut meta: SessionMeta) -> Result<Self, SessionError> {
        let (id, dir) = name::claim(parent, base)?;
        meta.id = id;
        meta.status = Status::Recording;
        write_meta(&dir, &meta)?;
        let timeline = Appender::create(dir.join(TIMELINE_FILE))?;
        let clock = Appender::create(dir.join(CLOCK_FILE))?;
        sync_dir(&dir);
        let syncer = Syncer::spawn(&dir)?;
        Ok(Self {
            dir,
            meta,
            timeline,
            clock,
            segment: None,
            segments: 0,
            pairs: Vec::new(),
            last_sync: Instant::now(),
            syncer,
            updates: None,
            publisher: None,
        })
    }

    /// The session's folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn meta(&self) -> &SessionMeta {
        &self.meta
    }

    /// Publishes what is recorded from now on through `publisher` as it happens.
    pub fn publish(&mut self, publisher: Publisher) {
        self.publisher = Some(publisher);
    }

    /// Notes the OpenFace the session started, in `session.json` at once: a session cut
    /// short still names it.
    pub fn set_openface(&mut self, record: OpenFaceRecord) -> Result<(), SessionError> {
        self.meta.openface = Some(record);
        write_meta(&self.dir, &self.meta)
    }

    /// Sets a known clock offset (a video's time placed on the session clock), in
    /// `session.json` at once.
    pub fn set_clock_offset(&mut self, offset_s: f64) -> Result<(), SessionError> {
        self.meta.clock = ClockSetting::Given { offset_s: round_us(offset_s) };
        write_meta(&self.dir, &self.meta)
    }

    /// Appends one step of the timeline (and publishes it).
    pub fn step(&mut self, step: &TimelineStep) -> Result<(), SessionError> {
        self.timeline_line(step)?;
        if let Some(publisher) = &mut self.publisher {
            publisher.step(step)?;
        }
        Ok(())
    }

    /// Appends one sample of a robot trajectory as it was shown (and publishes it).
    pub fn shown_sample(&mut self, sample: &ShownSample) -> Result<(), SessionError> {
        self.timeline_line(sample)?;
        if let Some(publisher) = &mut self.publisher {
            publisher.sample(sample)?;
        }
        Ok(())
    }

    /// Appends a pickup taken into the belief (and publishes it).
    pub fn belief_update(&mut self, update: &BeliefUpdateLine) -> Result<(), SessionError> {
        let updates = match &mut self.updates {
            Some(updates) => updates,
            None => self.updates.insert(Appender::create(self.dir.join(UPDATES_FILE))?),
        };
        let mut line = serde_json::to_vec(update).map_err(|e| updates.error(e.into()))?;
        line.push(b'\n');
        updates.write(&line)?;
        if let Some(publisher) = &self.publisher {
            publisher.update(update)?;
        }
        Ok(())
    }

    fn timeline_line(&mut self, item: &impl serde::Serialize) -> Result<(), SessionError> {
        let mut line = serde_json::to_vec(item).map_err(|e| self.timeline.error(e.into()))?;
        line.push(b'\n');
        self.timeline.write(&line)
    }

    /// Writes a whole file of the session, created new (a copy of what is shown).
    pub fn add_file(&mut self, name: &str, contents: &[u8]) -> Result<(), SessionError> {
        write_new(&self.dir.join(name), contents)
    }

    /// Appends the header line of the reaction stream.
    pub fn header(&mut self, text: &str, arrival_s: f64) -> Result<(), SessionError> {
        self.line(text, arrival_s, LineKind::Header)
    }

    /// Appends a data line and notes its timestamp for the clock estimate.
    pub fn frame(
        &mut self,
        text: &str,
        arrival_s: f64,
        timestamp_s: f64,
    ) -> Result<(), SessionError> {
        self.line(text, arrival_s, LineKind::Frame)?;
        if let Some(pairs) = self.pairs.last_mut() {
            // As stored in arrivals.csv, so readers recompute the same estimate.
            pairs.push((round_us(arrival_s), timestamp_s));
        }
        Ok(())
    }

    /// Appends a line that could not be used, marked as such.
    pub fn bad_line(&mut self, text: &str, arrival_s: f64) -> Result<(), SessionError> {
        self.line(text, arrival_s, LineKind::Bad)
    }

    /// Appends a data line of a face other than the session's: kept as received,
    /// not used for the clock estimate.
    pub fn other_face(&mut self, text: &str, arrival_s: f64) -> Result<(), SessionError> {
        self.line(text, arrival_s, LineKind::Frame)
    }

    /// The OpenFace output started over: later lines go to a new segment.
    pub fn restart_reactions(&mut self) -> Result<(), SessionError> {
        if let Some(mut segment) = self.segment.take() {
            segment.csv.flush(true)?;
            segment.arrivals.flush(true)?;
        }
        Ok(())
    }

    fn line(&mut self, text: &str, arrival_s: f64, kind: LineKind) -> Result<(), SessionError> {
        let segment = if let Some(segment) = &mut self.segment {
            segment
        } else {
            self.segments += 1;
            self.pairs.push(Vec::new());
            let csv = Appender::create(self.dir.join(openface_file(self.segments)))?;
            let mut arrivals = Appender::create(self.dir.join(arrivals_file(self.segments)))?;
            arrivals.write(format!("{ARRIVALS_HEADER}\n").as_bytes())?;
            self.segment.insert(Segment { csv, arrivals, lines: 0 })
        };
        segment.lines += 1;
        let mut bytes = Vec::with_capacity(text.len() + 1);
        bytes.extend_from_slice(text.as_bytes());
        bytes.push(b'\n');
        segment.csv.write(&bytes)?;
        let row = Arrival { line: segment.lines, arrival_s, kind }.to_row();
        segment.arrivals.write(row.as_bytes())
    }

    /// Writes OpenFace's final version of the current segment's file, byte for byte,
    /// beside the live rows (`openface-final.csv`).
    pub fn final_file(&mut self, bytes: &[u8]) -> Result<(), SessionError> {
        write_new(&self.dir.join(openface_final_file(self.segments.max(1))), bytes)
    }

    /// The segment the next clock sample belongs to (1-based; 0 before any line).
    pub fn segment(&self) -> usize {
        self.segments
    }

    /// Appends a clock-alignment sample.
    pub fn clock_sample(&mut self, sample: &ClockSample) -> Result<(), SessionError> {
        let mut line = serde_json::to_vec(sample).map_err(|e| self.clock.error(e.into()))?;
        line.push(b'\n');
        self.clock.write(&line)
    }

    /// Hands everything written to the system, and has it synced to disk (without
    /// waiting) when the last sync is [`SYNC_INTERVAL`] ago; reports a sync that failed.
    pub fn flush(&mut self) -> Result<(), SessionError> {
        if let Some(error) = self.syncer.failure() {
            return Err(error);
        }
        self.flush_all(false)?;
        if self.last_sync.elapsed() >= SYNC_INTERVAL && self.syncer.sync(self.to_sync()) {
            self.last_sync = Instant::now();
        }
        Ok(())
    }

    /// The data files, for the [`Syncer`].
    fn to_sync(&self) -> SyncBatch {
        let mut files = vec![self.timeline.to_sync(), self.clock.to_sync()];
        files.extend(self.updates.as_ref().map(Appender::to_sync));
        if let Some(segment) = &self.segment {
            files.extend([segment.csv.to_sync(), segment.arrivals.to_sync()]);
        }
        files
    }

    fn flush_all(&mut self, sync: bool) -> Result<(), SessionError> {
        self.timeline.flush(sync)?;
        self.clock.flush(sync)?;
        if let Some(updates) = &mut self.updates {
            updates.flush(sync)?;
        }
        if let Some(segment) = &mut self.segment {
            segment.csv.flush(sync)?;
            segment.arrivals.flush(sync)?;
        }
        Ok(())
    }

    /// The clock offset of each reaction segment so far, over all its lines.
    pub fn clock_estimates(&self) -> Vec<clock::ClockEstimate> {
        self.pairs.iter().filter_map(|p| clock::estimate(p.iter().copied())).collect()
    }

    /// Removes the session folder this recorder created, for a session that recorded
    /// nothing (its OpenFace ended before its first row).
    pub fn discard(self) {
        let dir = self.dir.clone();
        drop(self);
        let _ = std::fs::remove_dir_all(dir);
    }

    /// Finalises the session: syncs the data, adds the annotations if any, and rewrites
    /// `session.json` with the status, how it ended and the clock estimates.
    pub fn finish(
        mut self,
        status: Status,
        end: EndNote,
        annotations: Option<&Annotations>,
    ) -> Result<PathBuf, SessionError> {
        if let Some(error) = self.syncer.failure() {
            return Err(error);
        }
        self.flush_all(true)?;
        if let Some(annotations) = annotations {
            write_new(&self.dir.join(ANNOTATIONS_FILE), annotations.to_json().as_bytes())?;
        }
        if matches!(self.meta.clock, ClockSetting::Estimated { .. }) {
            self.meta.clock = ClockSetting::Estimated { segments: self.clock_estimates() };
        }
        self.meta.status = status;
        self.meta.end = Some(end);
        write_meta(&self.dir, &self.meta)?;
        // Published once the session is safe on disk.
        if let (Some(publisher), Some(end)) = (&self.publisher, &self.meta.end) {
            publisher.end(status, end)?;
        }
        Ok(self.dir)
    }
}

/// A whole session's contents, for [`write_session`].
#[derive(Debug, Clone, Copy)]
pub struct SessionParts<'a> {
    pub shown: SessionShown<'a>,
    /// The reaction segments (usually one, or none), written byte for byte.
    pub reactions: &'a [ReactionFiles<'a>],
    pub annotations: Option<&'a Annotations>,
    /// Other files kept in the session folder: `(name, contents)`.
    pub extra_files: &'a [(&'a str, &'a [u8])],
}

/// One reaction segment of a whole session: its OpenFace CSV and, when the lines'
/// arrival times are known, its `arrivals.csv` rows.
#[derive(Debug, Clone, Copy)]
pub struct ReactionFiles<'a> {
    pub csv: Contents<'a>,
    pub arrivals: Option<&'a [u8]>,
}

/// What a file of a whole session holds: bytes in memory, or a copy of a file read a
/// block at a time (an imported OpenFace CSV of any length).
#[derive(Debug, Clone, Copy)]
pub enum Contents<'a> {
    Bytes(&'a [u8]),
    CopyOf(&'a Path),
}

impl<'a> ReactionFiles<'a> {
    /// A segment without arrival times (generated sessions).
    pub fn csv(csv: &'a [u8]) -> Self {
        Self { csv: Contents::Bytes(csv), arrivals: None }
    }

    /// A segment without arrival times copied from the file `csv` (imports).
    pub fn copy_of(csv: &'a Path) -> Self {
        Self { csv: Contents::CopyOf(csv), arrivals: None }
    }
}

/// What a whole session showed, for [`SessionParts`].
#[derive(Debug, Clone, Copy)]
pub enum SessionShown<'a> {
    /// Robotaxi: the timeline's steps.
    Steps(&'a [TimelineStep]),
    /// Robot sorting: the samples as shown, and copies of the trajectory and its table.
    Trajectory { samples: &'a [ShownSample], trajectory: &'a Trajectory, table: &'a Table },
}

/// Writes a complete session named `base` (or `base-2`, ...) inside `parent`; returns
/// its folder. `session.json` comes last, so a folder without it was cut short.
pub fn write_session(
    parent: &Path,
    base: &str,
    mut meta: SessionMeta,
    parts: SessionParts<'_>,
) -> Result<PathBuf, SessionError> {
    let (id, dir) = name::claim(parent, base)?;
    meta.id = id;
    let timeline = match parts.shown {
        SessionShown::Steps(steps) => jsonl(steps, &dir)?,
        SessionShown::Trajectory { samples, trajectory, table } => {
            write_new(&dir.join(TRAJECTORY_FILE), trajectory.to_csv().as_bytes())?;
            write_new(&dir.join(TABLE_FILE), table.to_json().as_bytes())?;
            jsonl(samples, &dir)?
        }
    };
    write_new(&dir.join(TIMELINE_FILE), &timeline)?;
    for (index, segment) in parts.reactions.iter().enumerate() {
        let path = dir.join(openface_file(index + 1));
        match segment.csv {
            Contents::Bytes(bytes) => write_new(&path, bytes)?,
            Contents::CopyOf(from) => copy_new(from, &path)?,
        }
        if let Some(arrivals) = segment.arrivals {
            write_new(&dir.join(arrivals_file(index + 1)), arrivals)?;
        }
    }
    if let Some(annotations) = parts.annotations {
        write_new(&dir.join(ANNOTATIONS_FILE), annotations.to_json().as_bytes())?;
    }
    for (name, contents) in parts.extra_files {
        write_new(&dir.join(name), contents)?;
    }
    write_meta(&dir, &meta)?;
    Ok(dir)
}

/// The timeline lines of `items`, one JSON object each.
fn jsonl(items: &[impl serde::Serialize], dir: &Path) -> Result<Vec<u8>, SessionError> {
    let mut timeline = Vec::new();
    for item in items {
        serde_json::to_writer(&mut timeline, item)
            .map_err(|e| SessionError::Write { path: dir.join(TIMELINE_FILE), source: e.into() })?;
        timeline.push(b'\n');
    }
    Ok(timeline)
}

/// Appends a proxy-test answer to a session's `proxy.jsonl`.
pub fn append_proxy_answer(dir: &Path, answer: &ProxyAnswer) -> Result<(), SessionError> {
    let path = dir.join(PROXY_FILE);
    let error = |source| SessionError::Write { path: path.clone(), source };
    if !answer.is_valid() {
        return Err(SessionError::Invalid {
            file: path,
            problem: "a ranking must name each object once".to_owned(),
        });
    }
    let mut line = serde_json::to_vec(answer).map_err(|e| error(e.into()))?;
    line.push(b'\n');
    let mut file = File::options().append(true).create(true).open(&path).map_err(error)?;
    file.write_all(&line).map_err(error)?;
    file.sync_data().map_err(error)
}

/// Saves a session's annotations (made after the recording, so replacing earlier
/// ones, atomically).
pub fn save_annotations(dir: &Path, annotations: &Annotations) -> Result<(), SessionError> {
    if !dir.join(META_FILE).exists() {
        return Err(SessionError::NotASession { dir: dir.to_owned() });
    }
    replace_atomically(dir, ANNOTATIONS_FILE, annotations.to_json().as_bytes())
}

/// Writes `session.json` atomically: a temporary file, synced, renamed over it.
fn write_meta(dir: &Path, meta: &SessionMeta) -> Result<(), SessionError> {
    let mut text = serde_json::to_string_pretty(meta)
        .map_err(|e| SessionError::Write { path: dir.join(META_FILE), source: e.into() })?;
    text.push('\n');
    replace_atomically(dir, META_FILE, text.as_bytes())
}

/// Replaces `dir/name` by `contents` through a synced temporary file renamed over it,
/// so a crash leaves the old file or the new one, never a mix.
fn replace_atomically(dir: &Path, name: &str, contents: &[u8]) -> Result<(), SessionError> {
    let path = dir.join(name);
    let temporary = dir.join(format!("{name}.tmp"));
    let write_error = |source| SessionError::Write { path: path.clone(), source };
    let mut file = File::create(&temporary).map_err(write_error)?;
    file.write_all(contents).map_err(write_error)?;
    file.sync_data().map_err(write_error)?;
    std::fs::rename(&temporary, &path).map_err(write_error)?;
    sync_dir(dir);
    Ok(())
}

/// Creates a file that must not exist yet.
fn create_new(path: &Path) -> Result<File, SessionError> {
    File::options()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|source| SessionError::Create { path: path.to_owned(), source })
}

/// Writes a new file whole and syncs it.
fn write_new(path: &Path, contents: &[u8]) -> Result<(), SessionError> {
    let mut file = create_new(path)?;
    let error = |source| SessionError::Write { path: path.to_owned(), source };
    file.write_all(contents).map_err(error)?;
    file.sync_data().map_err(error)
}

/// Copies `from` into the new file `to`, a block at a time, and syncs it.
fn copy_new(from: &Path, to: &Path) -> Result<(), SessionError> {
    let mut source =
        File::open(from).map_err(|source| SessionError::Read { path: from.to_owned(), source })?;
    let mut file = create_new(to)?;
    let error = |source| SessionError::Write { path: to.to_owned(), source };
    std::io::copy(&mut source, &mut file).map_err(error)?;
    file.sync_data().map_err(error)
}

/// Makes a folder's new entries durable (their names, not only their data).
fn sync_dir(dir: &Path) {
    // Some file systems cannot sync a folder; the files' own data is synced regardless.
    if let Ok(folder) = File::open(dir) {
        let _ = folder.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reactions::annotations::{Channel, Interval};
    use crate::robotaxi::{EpisodeConfig, ObjectKind};
    use crate::session::format::ReactionOrigin;
    use crate::session::open::Session;
    use crate::session::plan::ShownEpisode;
    use crate::study::protocol::StudyAgent;

    fn written(parent: &Path) -> PathBuf {
        let shown = ShownEpisode::play(
            StudyAgent::Passenger,
            1,
            EpisodeConfig { steps: 5, ..EpisodeConfig::STUDY },
        );
        let meta = SessionMeta {
            status: Status::Complete,
            ..SessionMeta::new(
                "p1",
                &shown,
                ReactionOrigin::Stdin,
                ClockSetting::Given { offset_s: 0.0 },
            )
        };
        let steps = shown.timeline_steps(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0], None);
        let parts = SessionParts {
            shown: SessionShown::Steps(&steps),
            reactions: &[],
            annotations: None,
            extra_files: &[],
        };
        write_session(parent, "p1-x", meta, parts).unwrap()
    }

    #[test]
    fn proxy_answers_append_and_annotations_replace() {
        let dir = tempfile::tempdir().unwrap();
        let session = written(dir.path());
        let ranking = [ObjectKind::Roadblock, ObjectKind::Passenger, ObjectKind::ParkedCar];
        for proxy in ["a", "b"] {
            append_proxy_answer(
                &session,
                &ProxyAnswer { proxy: proxy.into(), ranking, unix_ms: None, colours: None },
            )
            .unwrap();
        }
        let twice = [ObjectKind::Roadblock, ObjectKind::Roadblock, ObjectKind::ParkedCar];
        let bad = ProxyAnswer { proxy: "c".into(), ranking: twice, unix_ms: None, colours: None };
        assert!(
            append_proxy_answer(&session, &bad)
                .unwrap_err()
                .to_string()
                .contains("each object once")
        );
        for offset_s in [1.0, 2.0] {
            let interval = Interval { channel: Channel::Smile, onset_s: 0.5, offset_s };
            save_annotations(&session, &Annotations::new(vec![interval])).unwrap();
        }
        let opened = Session::open(&session).unwrap();
        let names: Vec<&str> = opened.proxy_answers.iter().map(|a| a.proxy.as_str()).collect();
        assert_eq!(names, ["a", "b"]);
        let intervals = &opened.annotations.unwrap().intervals;
        assert_eq!(intervals.len(), 1);
        assert!((intervals[0].offset_s - 2.0).abs() < 1e-12);
        assert!(save_annotations(dir.path(), &Annotations::default()).is_err(), "not a session");
    }
}
