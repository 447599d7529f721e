//! Long recordings at flat memory: `empathic features`, `predict`, `session import`,
//! `session check` and `session export --windows` (train's dataset: the pooled frames
//! and the windows around the reward events) on a full 714-column OpenFace CSV of 35,712
//! rows (about 150 MB, the size of issue 23's recording) and on one ten times longer,
//! each run as a child process whose peak resident memory (`ru_maxrss`) and wall time
//! are printed with its rows/s. The sessions are the study's first episode imported
//! with its 201 blocks spread over the whole CSV.
//!
//! The CSV is written by the OpenFace test double (`openface-double`, the real header
//! and FeatureExtraction's precision); the long file repeats its rows ten times. Both
//! stay in Cargo's temporary folder for the next run. `EMPATHIC_BASELINE=PATH` measures
//! another build of `empathic` (main before a change) in the same run, beside this one.
//!
//! `cargo bench --bench streaming`

use std::ffi::OsString;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use empathic::robotaxi::study_agent::study_episodes;

/// Rows of the recording measured in issue 23 (151 MB of real OpenFace 2.2 output).
const ROWS: usize = 35_712;
/// How many times longer the long file is.
const LONGER: usize = 10;

fn main() {
    // `cargo bench` passes `--bench`; a filter, when given, picks commands by name.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("streaming");
    std::fs::create_dir_all(&dir).expect("the bench folder is created");
    let short = dir.join(format!("openface-{ROWS}.csv"));
    let long = dir.join(format!("openface-{}.csv", ROWS * LONGER));
    if !short.is_file() {
        write_recording(&dir, &short);
    }
    if !long.is_file() {
        repeat_rows(&short, &long, LONGER);
    }
    let checkpoint =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bundled-cohort/final_0.safetensors");
    let mut builds = vec![("this build", PathBuf::from(env!("CARGO_BIN_EXE_empathic")))];
    if let Some(baseline) = std::env::var_os("EMPATHIC_BASELINE") {
        builds.insert(0, ("baseline", PathBuf::from(baseline)));
    }
    let episode = dir.join("episode.record");
    std::fs::write(&episode, study_episodes(1).swap_remove(0).to_legacy_text())
        .expect("the episode is written");
    // The numpy implementation of `features` (bench/features_numpy.py), on the same file.
    let numpy = numpy_available().then(|| ("numpy", PathBuf::from("python3")));
    if numpy.is_none() {
        println!("(numpy comparison left out: `python3 -c 'import numpy'` fails)");
    }
    println!(
        "{:<28} {:<11} {:>9} {:>9} {:>8} {:>8} {:>12} {:>10}",
        "command", "build", "rows", "MB", "s", "CPU s", "rows/s", "peak RSS"
    );
    for (rows, csv) in [(ROWS, &short), (ROWS * LONGER, &long)] {
        let megabytes = std::fs::metadata(csv).expect("the CSV exists").len() as f64 / 1e6;
        let session = imported_session(&dir, &builds[0].1, &episode, csv, rows);
        let windows = dir.join("windows.csv");
        let scratch = dir.join("import");
        let commands: [(&str, Vec<OsString>); 5] = [
            (
                "features --stride 5",
                command_line(&["features", "--stride", "5"], [csv.as_os_str()]),
            ),
            (
                "predict (bundled model)",
                command_line(&["predict", "--model"], [checkpoint.as_os_str(), csv.as_os_str()]),
            ),
            ("session import", import_args(&episode, csv, rows, &scratch)),
            ("session check", command_line(&["session", "check"], [session.as_os_str()])),
            (
                "session export --windows",
                command_line(
                    &["session", "export", "--windows"],
                    [windows.as_os_str(), session.as_os_str()],
                ),
            ),
        ];
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/features_numpy.py");
        let numpy_args = command_line(&[], [script.as_os_str(), csv.as_os_str()])
            .into_iter()
            .chain(command_line(&["--stride", "5", "--quiet"], []))
            .collect::<Vec<_>>();
        for (name, args) in &commands {
            if filter.as_deref().is_some_and(|f| !name.contains(f)) {
                continue;
            }
            // numpy on the short file only: the comparison (the long one takes minutes).
            let numpy_run = (name.starts_with("features") && rows == ROWS)
                .then_some(numpy.as_ref())
                .flatten()
                .map(|(build, python)| (*build, python, &numpy_args));
            let runs = builds.iter().map(|(build, binary)| (*build, binary, args)).chain(numpy_run);
            for (build, binary, args) in runs {
                // Each run writes anew: the import's sessions folder, the windows file.
                let _ = std::fs::remove_dir_all(&scratch);
                let _ = std::fs::remove_file(&windows);
                let run = measure(binary, args);
                println!(
                    "{name:<28} {build:<11} {rows:>9} {megabytes:>9.0} {:>8.2} {:>8.2} {:>12.0} {:>6.1} MiB",
                    run.wall.as_secs_f64(),
                    run.cpu.as_secs_f64(),
                    rows as f64 / run.wall.as_secs_f64(),
                    run.peak_rss_kib as f64 / 1024.0
                );
            }
        }
        let _ = std::fs::remove_dir_all(&scratch);
    }
}

/// Whether `python3` can import numpy.
fn numpy_available() -> bool {
    Command::new("python3")
        .args(["-c", "import numpy"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|status| status.success())
}

/// `words` then `paths`, as a command line.
fn command_line<'a>(
    words: &[&str],
    paths: impl IntoIterator<Item = &'a std::ffi::OsStr>,
) -> Vec<OsString> {
    words.iter().map(OsString::from).chain(paths.into_iter().map(OsString::from)).collect()
}

/// `session import` of `episode` watched over the whole of `csv` (`rows` frames at
/// 30 Hz: the 201 blocks spread evenly over it, their times in a `--step-times` file,
/// which every build reads) into the sessions folder `out`.
fn import_args(episode: &Path, csv: &Path, rows: usize, out: &Path) -> Vec<OsString> {
    let times = csv.with_extension("step-times");
    let step_s = rows as f64 / 30.0 / 200.0;
    let text = (0..=200).fold(String::new(), |mut text, i| {
        let _ = writeln!(text, "{:.6}", f64::from(i) * step_s);
        text
    });
    std::fs::write(&times, text).expect("the step times are written");
    command_line(&["session", "import", "--participant", "p1", "--record"], [episode.as_os_str()])
        .into_iter()
        .chain(command_line(&["--step-times"], [times.as_os_str()]))
        .chain(command_line(&["--openface-csv"], [csv.as_os_str()]))
        .chain(command_line(&["--out"], [out.as_os_str()]))
        .collect()
}

/// The session `session import` makes of `csv` with `binary` (the first build: an older
/// one may not read what a newer one writes), kept for the next run.
fn imported_session(dir: &Path, binary: &Path, episode: &Path, csv: &Path, rows: usize) -> PathBuf {
    let out = dir.join(format!("sessions-{rows}"));
    let session = out.join("p1-episode");
    if !session.join("session.json").is_file() {
        let _ = std::fs::remove_dir_all(&out);
        measure(binary, &import_args(episode, csv, rows, &out));
    }
    session
}

/// What one run of a command took.
struct Run {
    wall: Duration,
    /// The child's time on a CPU (user and system): on a loaded machine, steadier than
    /// the wall time.
    cpu: Duration,
    /// The child's peak resident memory (`ru_maxrss`, KiB on Linux).
    peak_rss_kib: i64,
}

/// Runs `binary args` with its output thrown away and waits for it with `wait4`, which
/// gives this one child's resource usage.
fn measure(binary: &Path, args: &[OsString]) -> Run {
    let start = Instant::now();
    #[expect(clippy::zombie_processes, reason = "reaped by wait4 below")]
    let child = Command::new(binary)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("empathic starts");
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: `rusage` is plain data that wait4 fills in; `status` and `usage` outlive
    // the call, and the child is reaped here, never through `child`.
    #[expect(unsafe_code, reason = "wait4, the only call that gives one child's rusage")]
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        let waited = libc::wait4(pid, &raw mut status, 0, &raw mut usage);
        assert_eq!(waited, pid, "wait4 reaps the child");
        usage
    };
    let wall = start.elapsed();
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "{} failed",
        binary.display()
    );
    let seconds = |t: libc::timeval| {
        Duration::from_secs(t.tv_sec.unsigned_abs())
            + Duration::from_micros(t.tv_usec.unsigned_abs())
    };
    let cpu = seconds(usage.ru_utime) + seconds(usage.ru_stime);
    Run { wall, cpu, peak_rss_kib: usage.ru_maxrss }
}

/// A full FeatureExtraction CSV of [`ROWS`] frames from the OpenFace test double.
fn write_recording(dir: &Path, csv: &Path) {
    let video = dir.join("video.avi");
    std::fs::write(&video, b"not decoded: the double takes the frame count from its knob")
        .expect("the stand-in video is written");
    let status = Command::new(env!("CARGO_BIN_EXE_openface-double"))
        .arg("-f")
        .arg(&video)
        .arg("-of")
        .arg(csv)
        .env("OPENFACE_DOUBLE_FRAMES", ROWS.to_string())
        .env("OPENFACE_DOUBLE_POSTPROCESS_MS", "0")
        .stdout(Stdio::null())
        .status()
        .expect("the OpenFace double runs");
    assert!(status.success(), "the OpenFace double wrote {}", csv.display());
}

/// `from`'s header, then its data rows `times` times over.
fn repeat_rows(from: &Path, to: &Path, times: usize) {
    let mut out = BufWriter::new(File::create(to).expect("the long CSV is created"));
    for pass in 0..times {
        let mut lines = BufReader::new(File::open(from).expect("the CSV opens")).split(b'\n');
        let header = lines.next().expect("a header").expect("the CSV reads");
        if pass == 0 {
            out.write_all(&header).and_then(|()| out.write_all(b"\n")).expect("written");
        }
        for line in lines {
            let line = line.expect("the CSV reads");
            out.write_all(&line).and_then(|()| out.write_all(b"\n")).expect("written");
        }
    }
    out.flush().expect("the long CSV is written");
}
