//! `openface-double`: a TEST DOUBLE of OpenFace 2.2's `FeatureExtraction`, built with the
//! crate so that tests (and CI, which has no OpenFace and no camera) can run, follow and
//! stop "OpenFace" as a lab does. Its frames are SIMULATED: no video is decoded and no
//! face is tracked. It is not for experiments.
//!
//! What it reproduces of the real program, byte for byte where a follower can tell:
//! - the command line: `-f FILE` (a video), `-device N` (a camera), `-of FILE`,
//!   `-out_dir DIR`, and the output selection `-aus -pose -gaze -2Dfp -3Dfp -pdmparams`
//!   (none of them: everything, as FeatureExtraction does); unknown flags are ignored;
//! - the CSV: the OpenFace 2.2 header (`", "` between names, the 714 columns of a full
//!   run or the selected groups), each number with FeatureExtraction's precision,
//!   written through an 8 KB buffer as `std::ofstream` does, so the file grows in 8 KB
//!   chunks that end mid-line, and the rest on close;
//! - timing: a video is processed as fast as it can be (or at `OPENFACE_DOUBLE_SPEED`
//!   frames per second), its timestamps being video time; a camera delivers frames at
//!   its frame rate, stamped with seconds since capture start, until the process is
//!   killed (as the real one, it then dies with its buffer unwritten and nothing is
//!   post-processed) or, with `OPENFACE_DOUBLE_FRAMES`, until it stops as if `q` was
//!   pressed in OpenFace's window (then it closes its file as at the end of a video);
//! - with `-aus`, after the last frame: "Postprocessing the Action Unit
//!   predictions", the file read back whole (on a named pipe this blocks for ever, as
//!   it does in OpenFace), then truncated and written again line by line, each line
//!   flushed, with changed AU values (the person-specific renormalisation) and AU
//!   presence at two decimals;
//! - what it prints on standard output (model loading, "Device or file opened",
//!   "Starting tracking", the progress percentages, the closing lines), and its exit
//!   codes (a missing video is a message and exit 0, as in OpenFace).
//!
//! The real program prints no version; the double prints one line naming itself, so a
//! session recorded through it says SIMULATED in its metadata.
//!
//! Knobs (environment variables, all optional):
//! - `OPENFACE_DOUBLE_FRAMES`: frames of the video (default: from an AVI header, else
//!   90), or the camera frames after which it stops as if `q` was pressed (default: runs
//!   until killed);
//! - `OPENFACE_DOUBLE_FPS`: the video's or the camera's frame rate (default: from an AVI
//!   header, else 30);
//! - `OPENFACE_DOUBLE_SPEED`: video frames processed per second (default 0: as fast as
//!   it can);
//! - `OPENFACE_DOUBLE_POSTPROCESS_MS`: the time the AU predictions take to recompute
//!   before the file is rewritten (default 10 ms plus 0.1 ms a frame; 0 rewrites at
//!   once, harder on a follower than OpenFace is);
//! - `OPENFACE_DOUBLE_REWRITE_DELAY_MS`: pause after each rewritten line (a slow
//!   rewrite; default 0);
//! - `OPENFACE_DOUBLE_LOST`: `FIRST-LAST`, frames in which the face is not tracked;
//! - `OPENFACE_DOUBLE_CRASH_AFTER`: frames after which it aborts (a crash: its buffer
//!   is lost, nothing is post-processed);
//! - `OPENFACE_DOUBLE_DEVICES`: how many cameras exist (default 1);
//! - `OPENFACE_DOUBLE_WRITE_LOG`: a file where, at each write of the CSV, a line per
//!   data row that write completes says `FRAME UNIX_NS`: the row's frame number and the
//!   wall clock just before the write (for latency benchmarks; the real program keeps
//!   no such log).

use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// libstdc++'s `filebuf` buffer (BUFSIZ).
const BUFFER: usize = 8192;
const AUS_R: [&str; 17] = [
    "AU01", "AU02", "AU04", "AU05", "AU06", "AU07", "AU09", "AU10", "AU12", "AU14", "AU15", "AU17",
    "AU20", "AU23", "AU25", "AU26", "AU45",
];
const AUS_C: [&str; 18] = [
    "AU01", "AU02", "AU04", "AU05", "AU06", "AU07", "AU09", "AU10", "AU12", "AU14", "AU15", "AU17",
    "AU20", "AU23", "AU25", "AU26", "AU28", "AU45",
];
const EYE_LANDMARKS: usize = 56;
const FACE_LANDMARKS: usize = 68;
const MODES: usize = 34;

/// Which column groups are written (`RecorderOpenFaceParameters`).
#[derive(Debug, Clone, Copy)]
#[expect(clippy::struct_excessive_bools, reason = "OpenFace's own output switches")]
struct Outputs {
    gaze: bool,
    pose: bool,
    landmarks_2d: bool,
    landmarks_3d: bool,
    pdm: bool,
    aus: bool,
}

#[derive(Debug)]
enum Input {
    Video(PathBuf),
    Camera(u32),
}

#[derive(Debug)]
struct Args {
    input: Option<Input>,
    output_file: Option<PathBuf>,
    out_dir: Option<PathBuf>,
    outputs: Outputs,
}

fn parse_args(arguments: &[String]) -> Args {
    let mut args = Args {
        input: None,
        output_file: None,
        out_dir: None,
        outputs: Outputs {
            gaze: false,
            pose: false,
            landmarks_2d: false,
            landmarks_3d: false,
            pdm: false,
            aus: false,
        },
    };
    let mut any_output = false;
    let mut i = 1;
    while i < arguments.len() {
        let value = arguments.get(i + 1);
        let mut takes_value = false;
        match arguments[i].as_str() {
            "-f" => {
                args.input = value.map(|v| Input::Video(PathBuf::from(v)));
                takes_value = true;
            }
            "-device" => {
                args.input = value.and_then(|v| v.parse().ok()).map(Input::Camera);
                takes_value = true;
            }
            "-of" => {
                args.output_file = value.map(PathBuf::from);
                takes_value = true;
            }
            "-out_dir" => {
                args.out_dir = value.map(PathBuf::from);
                takes_value = true;
            }
            "-aus" => (args.outputs.aus, any_output) = (true, true),
            "-pose" => (args.outputs.pose, any_output) = (true, true),
            "-gaze" => (args.outputs.gaze, any_output) = (true, true),
            "-2Dfp" => (args.outputs.landmarks_2d, any_output) = (true, true),
            "-3Dfp" => (args.outputs.landmarks_3d, any_output) = (true, true),
            "-pdmparams" => (args.outputs.pdm, any_output) = (true, true),
            _ => {}
        }
        i += if takes_value { 2 } else { 1 };
    }
    if !any_output {
        args.outputs = Outputs {
            gaze: true,
            pose: true,
            landmarks_2d: true,
            landmarks_3d: true,
            pdm: true,
            aus: true,
        };
    }
    args
}

/// The CSV header, as `RecorderCSV` writes it for a sequence.
fn header(outputs: Outputs) -> String {
    let mut names: Vec<String> =
        ["frame", "face_id", "timestamp", "confidence", "success"].map(String::from).into();
    if outputs.gaze {
        names.extend(
            ["gaze_0_x", "gaze_0_y", "gaze_0_z", "gaze_1_x", "gaze_1_y", "gaze_1_z"]
                .map(String::from),
        );
        names.extend(["gaze_angle_x", "gaze_angle_y"].map(String::from));
        for axis in ["x", "y", "X", "Y", "Z"] {
            names.extend((0..EYE_LANDMARKS).map(|i| format!("eye_lmk_{axis}_{i}")));
        }
    }
    if outputs.pose {
        names.extend(
            ["pose_Tx", "pose_Ty", "pose_Tz", "pose_Rx", "pose_Ry", "pose_Rz"].map(String::from),
        );
    }
    if outputs.landmarks_2d {
        for axis in ["x", "y"] {
            names.extend((0..FACE_LANDMARKS).map(|i| format!("{axis}_{i}")));
        }
    }
    if outputs.landmarks_3d {
        for axis in ["X", "Y", "Z"] {
            names.extend((0..FACE_LANDMARKS).map(|i| format!("{axis}_{i}")));
        }
    }
    if outputs.pdm {
        names.extend(["p_scale", "p_rx", "p_ry", "p_rz", "p_tx", "p_ty"].map(String::from));
        names.extend((0..MODES).map(|i| format!("p_{i}")));
    }
    if outputs.aus {
        names.extend(AUS_R.iter().map(|au| format!("{au}_r")));
        names.extend(AUS_C.iter().map(|au| format!("{au}_c")));
    }
    names.join(", ")
}

/// A repeatable pseudo-random number in [0, 1) for frame `frame`, stream `k`
/// (`SplitMix64`), so every run of the double writes the same values.
fn noise(frame: u64, k: u64) -> f64 {
    let mut z = frame
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(k.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1_u64 << 53) as f64
}

/// The AU values of one frame: 17 intensities in [0, 5] and 18 presences (0 or 1).
fn aus(frame: u64, tracked: bool) -> ([f64; 17], [f64; 18]) {
    let mut r = [0.0; 17];
    let mut c = [0.0; 18];
    if tracked {
        let t = frame as f64 / 30.0;
        for (i, v) in r.iter_mut().enumerate() {
            let wave = (t * (0.3 + i as f64 * 0.07)).sin().max(0.0);
            *v = (wave * 2.5 + noise(frame, i as u64) * 0.6).min(5.0);
        }
        for (i, v) in c.iter_mut().enumerate() {
            let intensity = r.get(i).copied().unwrap_or(r[16]);
            *v = if intensity > 1.0 { 1.0 } else { 0.0 };
        }
    }
    (r, c)
}

/// Appends `, value` with `decimals` places, as `std::fixed << setprecision` prints it.
fn field(out: &mut String, value: f64, decimals: usize) {
    let _ = write!(out, ", {value:.decimals$}");
}

/// One data row as `RecorderCSV::WriteLine` writes it (without its line ending).
fn row(outputs: Outputs, frame: u64, timestamp: f64, tracked: bool) -> String {
    let mut out = String::with_capacity(5000);
    let confidence = if tracked { 0.93 + noise(frame, 100) * 0.05 } else { 0.03 };
    let _ = write!(out, "{frame}, 0, {timestamp:.3}, {confidence:.2}, {}", u8::from(tracked));
    let t = frame as f64 / 30.0;
    if outputs.gaze {
        for k in 0..6 {
            field(&mut out, noise(frame, 200 + k) * 0.4 - 0.2, 6);
        }
        field(&mut out, noise(frame, 210) * 0.2 - 0.1, 3);
        field(&mut out, noise(frame, 211) * 0.2, 3);
        for k in 0..EYE_LANDMARKS * 5 {
            field(&mut out, 300.0 + noise(frame, 300 + k as u64) * 200.0, 1);
        }
    }
    if outputs.pose {
        field(&mut out, 12.0 + (t * 0.5).sin() * 4.0, 1);
        field(&mut out, -8.0 + noise(frame, 1) * 2.0, 1);
        field(&mut out, 580.0 + noise(frame, 2) * 10.0, 1);
        // A nod now and then: pitch swings, yaw stays nearly still.
        field(&mut out, 0.1 + (t * 2.0).sin() * 0.08, 3);
        field(&mut out, -0.05 + noise(frame, 3) * 0.02, 3);
        field(&mut out, 0.02 + noise(frame, 4) * 0.01, 3);
    }
    if outputs.landmarks_2d {
        for k in 0..FACE_LANDMARKS * 2 {
            field(&mut out, 250.0 + noise(frame, 600 + k as u64) * 300.0, 1);
        }
    }
    if outputs.landmarks_3d {
        for k in 0..FACE_LANDMARKS * 3 {
            field(&mut out, -60.0 + noise(frame, 800 + k as u64) * 700.0, 1);
        }
    }
    if outputs.pdm {
        for k in 0..6 + MODES {
            field(&mut out, noise(frame, 1100 + k as u64) * 2.0 - 1.0, 3);
        }
    }
    if outputs.aus {
        let (r, c) = aus(frame, tracked);
        for v in r {
            field(&mut out, v, 2);
        }
        for v in c {
            field(&mut out, v, 1);
        }
    }
    out
}

/// An output file written as `std::ofstream` writes it: through an 8 KB buffer.
struct Buffered {
    file: File,
    buffer: Vec<u8>,
    /// `OPENFACE_DOUBLE_WRITE_LOG`, and the frames whose line ends in the buffer.
    log: Option<File>,
    ended: Vec<u64>,
}

impl Buffered {
    fn new(file: File, log: Option<File>) -> Self {
        Self { file, buffer: Vec::with_capacity(BUFFER), log, ended: Vec::new() }
    }

    /// Writes `bytes`, the whole line of data row `frame` when it is one.
    fn write(&mut self, bytes: &[u8], frame: Option<u64>) {
        for (i, &byte) in bytes.iter().enumerate() {
            self.buffer.push(byte);
            if i + 1 == bytes.len() {
                self.ended.extend(frame);
            }
            if self.buffer.len() == BUFFER {
                self.spill();
            }
        }
    }

    /// Writes the buffer to the file, and to the log the rows it completes.
    fn spill(&mut self) {
        let at = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let _ = self.file.write_all(&self.buffer);
        self.buffer.clear();
        if let Some(log) = &mut self.log {
            let mut lines = String::new();
            for frame in self.ended.drain(..) {
                let _ = writeln!(lines, "{frame} {at}");
            }
            let _ = log.write_all(lines.as_bytes());
        }
        self.ended.clear();
    }

    fn close(mut self) {
        self.spill();
    }
}

/// Standard output as `std::cout << ... << std::endl` writes it.
fn say(text: &str) {
    let mut out = std::io::stdout();
    let _ = writeln!(out, "{text}");
    let _ = out.flush();
}

fn env_number(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

/// Frame count and frame rate from an AVI file's main header (`avih`), if it is one.
fn avi_header(path: &Path) -> Option<(u64, f64)> {
    let mut head = vec![0_u8; 256];
    let n = File::open(path).ok()?.read(&mut head).ok()?;
    let head = &head[..n];
    if head.get(..4)? != b"RIFF" || head.get(8..12)? != b"AVI " {
        return None;
    }
    let at = head.windows(4).position(|w| w == b"avih")? + 8;
    let word = |k: usize| {
        head.get(at + 4 * k..at + 4 * k + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let micros_per_frame = word(0)?;
    let frames = word(4)?;
    (micros_per_frame > 0).then(|| (u64::from(frames), 1e6 / f64::from(micros_per_frame)))
}

fn lost_frames() -> Option<(u64, u64)> {
    let text = std::env::var("OPENFACE_DOUBLE_LOST").ok()?;
    let (first, last) = text.split_once('-')?;
    Some((first.trim().parse().ok()?, last.trim().parse().ok()?))
}

/// Where the CSV goes, as `RecorderOpenFace` decides: `-of` inside `-out_dir` (or as
/// given when absolute), else the input's name inside `-out_dir` (default
/// `processed`).
fn output_path(args: &Args) -> PathBuf {
    let dir = args.out_dir.clone();
    let name = match (&args.output_file, &args.input) {
        (Some(file), _) => file.with_extension("csv"),
        (None, Some(Input::Video(video))) => {
            PathBuf::from(video.file_stem().unwrap_or_default()).with_extension("csv")
        }
        (None, _) => {
            let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
            PathBuf::from(format!("webcam_{secs}.csv"))
        }
    };
    if name.is_absolute() {
        return name;
    }
    match (dir, &args.output_file) {
        (Some(dir), _) => dir.join(name),
        (None, Some(_)) => name,
        (None, None) => Path::new("processed").join(name),
    }
}

#[expect(clippy::too_many_lines, reason = "FeatureExtraction's main, step by step as it runs")]
fn main() {
    let arguments: Vec<String> = std::env::args().collect();
    if arguments.len() == 1 {
        let mut out = std::io::stdout();
        let _ = writeln!(out, "For command line arguments see:");
        let _ = write!(
            out,
            " https://github.com/TadasBaltrusaitis/OpenFace/wiki/Command-line-arguments"
        );
        let _ = out.flush();
        return;
    }
    say(
        "openface-double 0.1.0: a test double of OpenFace 2.2.0 FeatureExtraction (SIMULATED frames, no face is tracked)",
    );
    say("Reading the landmark detector/tracker from: ./model/main_ceclm_general.txt");
    say("Reading the landmark detector module from: ./model/cen_general.txt");
    say("Reading the PDM module from: ./model/pdms/In-the-wild_aligned_PDM_68.txt....Done");
    say("Reading the MTCNN face detector from: ./model/mtcnn_detector/MTCNN_detector.txt");
    say("Reading the AU analysis module from: ./AU_predictors/main_dynamic_svms.txt");
    let args = parse_args(&arguments);
    let devices = env_number("OPENFACE_DOUBLE_DEVICES").unwrap_or(1.0) as u32;
    let (frames, fps, camera) = match &args.input {
        Some(Input::Video(path)) => {
            say(&format!("Attempting to read from file: {}", path.display()));
            if !path.is_file() {
                say(&format!("Failed to open the video file at location: {}", path.display()));
                return;
            }
            let avi = avi_header(path);
            let frames = env_number("OPENFACE_DOUBLE_FRAMES")
                .map(|n| n as u64)
                .or(avi.map(|(n, _)| n))
                .unwrap_or(90);
            let fps = env_number("OPENFACE_DOUBLE_FPS").or(avi.map(|(_, f)| f)).unwrap_or(30.0);
            (Some(frames), fps, false)
        }
        Some(Input::Camera(device)) => {
            say(&format!("Attempting to read from device: {device}"));
            if *device >= devices {
                say(&format!("Failed to open a webcam at device: {device}"));
                return;
            }
            let frames = env_number("OPENFACE_DOUBLE_FRAMES").map(|n| n as u64);
            (frames, env_number("OPENFACE_DOUBLE_FPS").unwrap_or(30.0), true)
        }
        None => {
            say("No input specified (-f or -device)");
            return;
        }
    };
    say("Device or file opened");
    if camera {
        say(
            "WARNING: using a webcam in feature extraction, Action Unit predictions will not be as accurate in real-time webcam mode",
        );
        say(
            "WARNING: using a webcam in feature extraction, forcing visualization of tracking to allow quitting the application (press q)",
        );
    }
    let path = output_path(&args);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        let _ = std::fs::create_dir_all(dir);
    }
    let Ok(file) = File::create(&path) else {
        say(&format!("Error: could not open the output file {}", path.display()));
        std::process::exit(1);
    };
    let log = std::env::var_os("OPENFACE_DOUBLE_WRITE_LOG").and_then(|p| File::create(p).ok());
    let mut csv = Buffered::new(file, log);
    csv.write(header(args.outputs).as_bytes(), None);
    csv.write(b"\n", None);
    say("Starting tracking");

    let speed = env_number("OPENFACE_DOUBLE_SPEED").unwrap_or(0.0);
    let crash_after = env_number("OPENFACE_DOUBLE_CRASH_AFTER").map(|n| n as u64);
    let lost = lost_frames();
    let start = Instant::now();
    let mut reported = 0_u64;
    let mut written = Vec::new();
    let mut frame = 1_u64;
    while frames.is_none_or(|n| frame <= n) {
        let pace = if camera { fps } else { speed };
        if pace > 0.0 {
            let due = start + Duration::from_secs_f64((frame - 1) as f64 / pace);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        let timestamp =
            if camera { start.elapsed().as_secs_f64() } else { (frame - 1) as f64 / fps };
        let tracked = !lost.is_some_and(|(a, b)| (a..=b).contains(&frame));
        let mut line = row(args.outputs, frame, timestamp, tracked);
        line.push('\n');
        csv.write(line.as_bytes(), Some(frame));
        written.push(tracked);
        if let Some(total) = frames.filter(|_| !camera) {
            while reported <= 10 && frame * 10 >= total * reported {
                let mut out = std::io::stdout();
                let _ = write!(out, "{}% ", reported * 10);
                if reported == 10 {
                    let _ = writeln!(out);
                }
                let _ = out.flush();
                reported += 1;
            }
        }
        if crash_after == Some(frame) {
            eprintln!("openface-double: simulated crash after frame {frame}");
            std::process::abort();
        }
        frame += 1;
    }
    say("Closing output recorder");
    csv.close();
    say("Closing input reader");
    say("Closed successfully");
    if args.outputs.aus {
        say("Postprocessing the Action Unit predictions");
        postprocess(&path, &written);
    }
}

/// `FaceAnalyser::PostprocessOutputFile`: reads the whole file back, then truncates it and
/// writes every line again, each flushed, with the AU columns recomputed.
fn postprocess(path: &Path, tracked: &[bool]) {
    // Reading a named pipe back blocks here until someone writes to it: for ever.
    let Ok(text) = std::fs::read_to_string(path) else { return };
    let lines: Vec<&str> = text.lines().collect();
    let Some(header) = lines.first() else { return };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let Some(begin) = names.iter().position(|n| n.starts_with("AU")) else { return };
    let finals = renormalised(tracked);
    let computing =
        env_number("OPENFACE_DOUBLE_POSTPROCESS_MS").unwrap_or(10.0 + 0.1 * tracked.len() as f64);
    std::thread::sleep(Duration::from_secs_f64(computing.max(0.0) / 1000.0));
    let delay = env_number("OPENFACE_DOUBLE_REWRITE_DELAY_MS").unwrap_or(0.0);
    let Ok(mut out) = File::create(path) else { return };
    let _ = writeln!(out, "{header}");
    for (i, line) in lines.iter().skip(1).enumerate() {
        let mut rewritten = String::with_capacity(line.len() + 64);
        for (t, token) in line.split(',').enumerate() {
            if t > 0 {
                rewritten.push_str(", ");
            }
            match finals.get(i).and_then(|values| t.checked_sub(begin).and_then(|k| values.get(k)))
            {
                Some(value) => {
                    let _ = write!(rewritten, "{value:.2}");
                }
                None => rewritten.push_str(token.trim()),
            }
        }
        let _ = writeln!(out, "{rewritten}");
        if delay > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(delay / 1000.0));
        }
    }
}

/// The final AU values: intensities less each AU's median over the tracked frames
/// (OpenFace's person-specific correction), presences as they were.
fn renormalised(tracked: &[bool]) -> Vec<Vec<f64>> {
    let live: Vec<([f64; 17], [f64; 18])> =
        tracked.iter().enumerate().map(|(i, &ok)| aus(i as u64 + 1, ok)).collect();
    let mut medians = [0.0; 17];
    for (k, median) in medians.iter_mut().enumerate() {
        let mut values: Vec<f64> =
            live.iter().zip(tracked).filter(|(_, ok)| **ok).map(|((r, _), _)| r[k]).collect();
        values.sort_by(f64::total_cmp);
        *median = values.get(values.len() / 2).copied().unwrap_or(0.0);
    }
    live.iter()
        .map(|(r, c)| {
            let mut values: Vec<f64> =
                r.iter().zip(medians).map(|(v, m)| (v - m * 0.5).clamp(0.0, 5.0)).collect();
            values.extend(c);
            values
        })
        .collect()
}
