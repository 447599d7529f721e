//! LSL through pylsl's liblsl: empathic's marker outlet received by a pylsl inlet, and
//! OpenFace rows a pylsl outlet pushes received by empathic's inlet.
//!
//! LSL's default discovery multicasts to the whole local network, so each test runs in
//! its own network namespace (`unshare --net`, as root) with only the loopback interface
//! up, and an `LSLAPICFG` file limiting discovery to this machine: nothing can leave
//! 127.0.0.0/8. A test that cannot create the namespace, or find liblsl or pylsl, fails
//! under `CI=true` and says why (and passes) elsewhere.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use empathic::lsl::Lsl;
use empathic::reactions::openface::Columns;
use empathic::session::Session;
use empathic::session::format::{ReactionOrigin, SessionMeta, Status, openface_file};
use empathic::session::markers::{Marker, session_markers};

use crate::on_pty::OnPty;
use crate::support;

/// Set inside the namespace, where the test body runs.
const INSIDE: &str = "EMPATHIC_LSL_TEST_NAMESPACE";

fn python_script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python").join(name)
}

/// Why the LSL tests cannot run here, if they cannot.
fn missing() -> Option<String> {
    if let Err(error) = Lsl::load() {
        return Some(error.to_string());
    }
    let pylsl = Command::new("python3").args(["-c", "import pylsl"]).output();
    if !pylsl.is_ok_and(|o| o.status.success()) {
        return Some("pylsl is not installed (pip install pylsl)".to_owned());
    }
    for tool in ["unshare", "ip"] {
        let found = Command::new("sh").args(["-c", &format!("command -v {tool}")]).output();
        if !found.is_ok_and(|o| o.status.success()) {
            return Some(format!("`{tool}` is not installed (util-linux, iproute2)"));
        }
    }
    None
}

fn cannot_run(why: &str) {
    assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true needs the LSL test: {why}");
    eprintln!("skipped: {why}; .ci/run installs what it needs and requires it");
}

/// Runs `body` in a new network namespace with only loopback up: this test binary runs
/// itself again there, for the one test `test`.
fn in_own_network(test: &str, body: impl FnOnce()) {
    if std::env::var_os(INSIDE).is_some() {
        let links = Command::new("ip").args(["-o", "link", "show", "up"]).output().unwrap();
        let links = String::from_utf8_lossy(&links.stdout).into_owned();
        assert!(
            links.lines().count() == 1 && links.contains(": lo:"),
            "only loopback may be up: {links}"
        );
        body();
        return;
    }
    if let Some(why) = missing() {
        return cannot_run(&why);
    }
    // liblsl's configuration: discovery on this machine only, over IPv4.
    let config = python_script("lsl_api.cfg");
    let output = Command::new("unshare")
        .args(["--net", "--", "sh", "-c", "ip link set lo up && exec \"$@\"", "sh"])
        .arg(std::env::current_exe().unwrap())
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env(INSIDE, "1")
        .env("LSLAPICFG", &config)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    if !output.status.success() && said.contains("unshare failed") {
        return cannot_run(&format!("no network namespace could be made: {said}"));
    }
    assert!(output.status.success(), "{said}");
    assert!(said.contains("1 passed"), "the test did not run inside: {said}");
    eprintln!("{said}");
}

/// A pylsl inlet on the named streams (`lsl_inlet.py`), ready once it is connected.
struct PylslInlet {
    child: std::process::Child,
    lines: std::io::Lines<BufReader<std::process::ChildStdout>>,
}

impl PylslInlet {
    /// Receives `names` (markers first) until `ends` episodes ended.
    fn start(ends: usize, names: &[&str]) -> Self {
        let mut child = Command::new("python3")
            .arg(python_script("lsl_inlet.py"))
            .args(["60", &ends.to_string()])
            .args(names)
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let lines = BufReader::new(child.stdout.take().unwrap()).lines();
        Self { child, lines }
    }

    /// Every sample received, by stream: (stamp, values), in the order they came.
    fn received(mut self) -> Vec<(String, f64, serde_json::Value)> {
        let mut samples = Vec::new();
        for line in self.lines.by_ref() {
            let line = line.unwrap();
            if line == "ready" || line.contains("time_correction") {
                continue;
            }
            let (name, stamp, values, _): (String, f64, serde_json::Value, f64) =
                serde_json::from_str(&line).unwrap_or_else(|e| panic!("{line}: {e}"));
            samples.push((name, stamp, values));
        }
        assert!(self.child.wait().unwrap().success(), "the inlet saw every episode end");
        samples
    }
}

/// The samples of stream `name`.
fn of<'a>(
    samples: &'a [(String, f64, serde_json::Value)],
    name: &'a str,
) -> impl Iterator<Item = (f64, &'a serde_json::Value)> + 'a {
    samples.iter().filter(move |s| s.0 == name).map(|s| (s.1, &s.2))
}

/// Checks that the markers received are every marker of the recorded `session`, in
/// order, with their content, each stamped at its time on the session clock; returns
/// LSL's clock when the session's read 0.
fn assert_published(markers: &[(f64, String)], session: &Session) -> f64 {
    let expected = session_markers(session);
    let texts: Vec<&str> = markers.iter().map(|m| m.1.as_str()).collect();
    assert_eq!(markers.len(), expected.len(), "{texts:#?}");
    let zero = markers[0].0 - expected[0].0;
    for ((stamp, text), (t_s, marker)) in markers.iter().zip(&expected) {
        let mut got = Marker::parse(text).unwrap();
        // The session's facts as they were at its start.
        if let Marker::EpisodeStart { session: Some(meta), .. } = &mut got {
            assert_eq!(meta.id, session.meta.id);
            assert_eq!(meta.status, Status::Recording);
            let Marker::EpisodeStart { session: Some(now), .. } = marker else { panic!() };
            **meta = SessionMeta {
                status: now.status,
                end: now.end.clone(),
                clock: now.clock.clone(),
                ..(**meta).clone()
            };
        }
        assert_eq!(got, *marker);
        assert!((stamp - zero - t_s).abs() < 1e-6, "{text} stamped {stamp}, due {}", zero + t_s);
    }
    zero
}

/// The one session recorded in `out`.
fn recorded(out: &Path) -> Session {
    let dirs: Vec<PathBuf> =
        std::fs::read_dir(out).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()).collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    Session::open(&dirs[0]).unwrap()
}

fn markers_of(samples: &[(String, f64, serde_json::Value)]) -> Vec<(f64, String)> {
    of(samples, "empathic-events").map(|(t, v)| (t, v[0].as_str().unwrap().to_owned())).collect()
}

#[test]
fn record_lsl_publishes_every_marker_of_its_episode_as_it_is_shown() {
    in_own_network(
        "lsl_loopback::record_lsl_publishes_every_marker_of_its_episode_as_it_is_shown",
        || {
            let dir = tempfile::tempdir().unwrap();
            let out = dir.path().join("lab");
            let inlet = PylslInlet::start(1, &["empathic-events"]);
            let output = support::empathic(&[
                "record",
                "--participant",
                "p1",
                "--out",
                out.to_str().unwrap(),
                "--headless",
                "--pace",
                "20",
                "--steps",
                "40",
                "--tail",
                "0",
                "--lsl",
                "--lsl-wait",
                "30",
            ]);
            let said = support::stdout(&output);
            assert!(output.status.success(), "{said}{}", support::stderr(&output));
            assert!(said.contains("LSL: publishing empathic-events (liblsl 1."), "{said}");
            assert!(said.contains("LSL: a consumer is connected"), "{said}");
            let samples = inlet.received();
            let session = recorded(&out);
            assert_published(&markers_of(&samples), &session);
            assert!(samples.iter().all(|s| s.0 == "empathic-events"));
        },
    );
}

#[test]
fn live_lsl_publishes_the_markers_the_belief_and_the_mapping() {
    in_own_network(
        "lsl_loopback::live_lsl_publishes_the_markers_the_belief_and_the_mapping",
        || {
            let dir = tempfile::tempdir().unwrap();
            let out = dir.path().join("lab");
            let names = ["empathic-events", "empathic-belief", "empathic-mapping"];
            let inlet = PylslInlet::start(1, &names);
            let output = support::empathic(&[
                "live",
                "--participant",
                "p1",
                "--out",
                out.to_str().unwrap(),
                "--headless",
                "--pace",
                "20",
                "--steps",
                "60",
                "--tail",
                "1",
                "--lsl",
                "--lsl-wait",
                "30",
                "--difficulty",
                "easy",
            ]);
            let said = support::stdout(&output);
            assert!(output.status.success(), "{said}{}", support::stderr(&output));
            assert!(
                said.contains("LSL: publishing empathic-events, empathic-belief, empathic-mapping"),
                "{said}"
            );
            let samples = inlet.received();
            let session = recorded(&out);
            let zero = assert_published(&markers_of(&samples), &session);
            // The belief each step was shown under, as the timeline holds it.
            let beliefs: Vec<(f64, Vec<f64>)> = of(&samples, "empathic-belief")
                .map(|(t, v)| (t, serde_json::from_value(v.clone()).unwrap()))
                .collect();
            let steps: Vec<_> = session.steps.iter().filter(|s| s.belief.is_some()).collect();
            assert_eq!(beliefs.len(), steps.len());
            for ((stamp, values), step) in beliefs.iter().zip(&steps) {
                assert_eq!(values[..6], step.belief.unwrap());
                assert!((values[6] - step.entropy.unwrap()).abs() < 1e-12);
                assert!((stamp - zero - step.t_s).abs() < 1e-6);
            }
            // Each pickup the belief took in: its step, and class probabilities.
            let pickups: Vec<usize> = session_markers(&session)
                .iter()
                .filter_map(|(_, m)| match m {
                    Marker::Pickup { step, .. } => Some(*step),
                    _ => None,
                })
                .collect();
            let updates: Vec<Vec<f64>> = of(&samples, "empathic-mapping")
                .map(|(_, v)| serde_json::from_value(v.clone()).unwrap())
                .collect();
            assert!(
                !updates.is_empty() && updates.len() <= pickups.len(),
                "{updates:?} {pickups:?}"
            );
            for update in &updates {
                assert!(pickups.contains(&(update[0] as usize)), "{update:?} {pickups:?}");
                assert!((update[1..].iter().sum::<f64>() - 1.0).abs() < 1e-5, "{update:?}");
            }
        },
    );
}

#[test]
fn study_run_lsl_publishes_every_marker_of_its_episode() {
    in_own_network("lsl_loopback::study_run_lsl_publishes_every_marker_of_its_episode", || {
        let dir = tempfile::tempdir().unwrap();
        let study = dir.path().join("study.toml");
        std::fs::write(
            &study,
            "name = \"LSL study\"\nsteps = 30\nsteps_per_second = 20\nvehicles = [\"bus\"]\n\
             [practice]\nenabled = false\n[[episode]]\nagent = \"passenger\"\n",
        )
        .unwrap();
        let sessions = dir.path().join("sessions");
        let inlet = PylslInlet::start(1, &["empathic-events"]);
        let mut pty = OnPty::study_run(&study, &sessions, &["--lsl", "--lsl-wait", "30"]);
        pty.wait_for("the instructions", |pty| pty.shows("Instructions"));
        // Past the instructions, then lease the vehicle: the episode runs.
        pty.type_keys("\r\r");
        // Received aside: the view must be read meanwhile, or it waits on its terminal.
        let receiving = std::thread::spawn(move || inlet.received());
        pty.wait_for("the episode recorded", |_| {
            recorded_named(&sessions, "p1-01-").is_some_and(|s| s.meta.status == Status::Complete)
        });
        let samples = receiving.join().unwrap();
        pty.close();
        let session = recorded_named(&sessions, "p1-01-").unwrap();
        assert_published(&markers_of(&samples), &session);
    });
}

/// The session in `sessions` whose name starts with `prefix`, once it can be read.
fn recorded_named(sessions: &Path, prefix: &str) -> Option<Session> {
    let dir = std::fs::read_dir(sessions)
        .ok()?
        .map(|e| e.unwrap().path())
        .find(|p| p.is_dir() && p.file_name().unwrap().to_string_lossy().starts_with(prefix))?;
    Session::open(&dir).ok()
}

#[test]
fn an_inlet_receives_every_openface_row_a_pylsl_outlet_pushed() {
    in_own_network(
        "lsl_loopback::an_inlet_receives_every_openface_row_a_pylsl_outlet_pushed",
        || {
            let lsl = Lsl::load().unwrap();
            let folder =
                Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
            let csv = std::fs::read_to_string(folder.join("openface.csv")).unwrap();
            let rows: Vec<&str> = csv.lines().take(301).collect();
            let dir = tempfile::tempdir().unwrap();
            let file = dir.path().join("rows.csv");
            std::fs::write(&file, rows.join("\n") + "\n").unwrap();
            let mut outlet = Command::new("python3")
                .arg(python_script("lsl_openface_outlet.py"))
                .args(["OpenFace-bridge", file.to_str().unwrap(), "100", "20"])
                .stdout(Stdio::piped())
                .spawn()
                .unwrap();
            let inlet = lsl.inlet("OpenFace-bridge", Duration::from_secs(20)).unwrap();
            inlet.open(Duration::from_secs(20)).unwrap();
            let labels: Vec<&str> = rows[0].split(',').map(str::trim).collect();
            assert_eq!(inlet.info().channel_labels(), labels);
            let mut received = Vec::new();
            let started = Instant::now();
            while received.len() < rows.len() - 1 && started.elapsed() < Duration::from_secs(30) {
                if let Some((_, values)) = inlet.pull(Duration::from_millis(500)).unwrap() {
                    received.push(values);
                }
            }
            assert_eq!(received.len(), rows.len() - 1);
            for (row, values) in rows[1..].iter().zip(&received) {
                let sent: Vec<f64> = row.split(',').map(|v| v.trim().parse().unwrap()).collect();
                assert_eq!(*values, sent);
            }
            let correction = inlet.time_correction(Duration::from_secs(5)).unwrap();
            assert!(correction.abs() < 0.001, "one machine, one clock: {correction}");
            let said =
                BufReader::new(outlet.stdout.take().unwrap()).lines().next().unwrap().unwrap();
            assert_eq!(said, format!("pushed {}", rows.len() - 1));
            assert!(outlet.wait().unwrap().success());
        },
    );
}

/// The first `rows` rows of a bundled session's OpenFace CSV, with its header, written
/// to `dir`: the file and its lines.
fn openface_rows(dir: &Path, rows: usize) -> (PathBuf, Vec<String>) {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
    let csv = std::fs::read_to_string(folder.join("openface.csv")).unwrap();
    let lines: Vec<String> = csv.lines().take(rows + 1).map(str::to_owned).collect();
    let file = dir.join("rows.csv");
    std::fs::write(&file, lines.join("\n") + "\n").unwrap();
    (file, lines)
}

/// A pylsl outlet of OpenFace rows (`lsl_openface_outlet.py`) named `name`, pushing the
/// rows of `file` at 100 a second once an inlet is connected.
fn pylsl_outlet(name: &str, file: &Path) -> std::process::Child {
    Command::new("python3")
        .arg(python_script("lsl_openface_outlet.py"))
        .args([name, file.to_str().unwrap(), "100", "30"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap()
}

fn fields(line: &str) -> Vec<f64> {
    line.split(',').map(|v| v.trim().parse().unwrap()).collect()
}

#[test]
fn record_lsl_openface_records_every_row_a_pylsl_outlet_pushed() {
    in_own_network(
        "lsl_loopback::record_lsl_openface_records_every_row_a_pylsl_outlet_pushed",
        || {
            let dir = tempfile::tempdir().unwrap();
            let (file, lines) = openface_rows(dir.path(), 200);
            let mut outlet = pylsl_outlet("OpenFace-bridge", &file);
            let out = dir.path().join("lab");
            let output = support::empathic(&[
                "record",
                "--participant",
                "p1",
                "--out",
                out.to_str().unwrap(),
                "--headless",
                "--pace",
                "20",
                "--steps",
                "100",
                "--tail",
                "1",
                "--lsl-openface",
                "OpenFace-bridge",
            ]);
            let said = support::stdout(&output);
            assert!(output.status.success(), "{said}{}", support::stderr(&output));
            let pushed =
                BufReader::new(outlet.stdout.take().unwrap()).lines().next().unwrap().unwrap();
            assert_eq!(pushed, "pushed 200");
            assert!(outlet.wait().unwrap().success());
            assert!(
                said.contains("reactions: OpenFace over LSL, stream OpenFace-bridge"),
                "{said}"
            );
            assert!(said.contains("LSL stream OpenFace-bridge: clock offset "), "{said}");
            assert!(said.contains(", 0 dropped"), "{said}");
            let session = recorded(&out);
            assert_eq!(
                session.meta.reactions,
                ReactionOrigin::Lsl { stream: "OpenFace-bridge".to_owned() }
            );
            // Every row, in order, with its values; the header is the channel labels.
            let csv = std::fs::read_to_string(session.dir.join(openface_file(1))).unwrap();
            let recorded: Vec<&str> = csv.lines().collect();
            let labels: Vec<&str> = lines[0].split(',').map(str::trim).collect();
            assert_eq!(recorded[0], labels.join(", "));
            assert_eq!(recorded.len(), lines.len(), "{} rows of 200 recorded", recorded.len() - 1);
            for (got, sent) in recorded[1..].iter().zip(&lines[1..]) {
                assert_eq!(fields(got), fields(sent));
            }
            assert_eq!(session.frame_count(), 200);
        },
    );
}

#[test]
fn lsl_openface_refuses_a_missing_stream_and_one_without_openface_columns() {
    in_own_network(
        "lsl_loopback::lsl_openface_refuses_a_missing_stream_and_one_without_openface_columns",
        || {
            let dir = tempfile::tempdir().unwrap();
            let out = dir.path().join("lab");
            let record = |stream: &str| {
                support::empathic(&[
                    "record",
                    "--participant",
                    "p1",
                    "--out",
                    out.to_str().unwrap(),
                    "--headless",
                    "--lsl-openface",
                    stream,
                ])
            };
            let output = record("No-such-stream");
            let stderr = support::stderr(&output);
            assert_eq!(output.status.code(), Some(2), "{stderr}");
            assert!(
                stderr.contains(
                    "--lsl-openface No-such-stream: no LSL stream named \"No-such-stream\" was \
                     found within 10.0 s"
                ),
                "{stderr}"
            );
            // A bridge of a few columns only: refused as a CSV of that header is.
            let header = "frame, face_id, timestamp, confidence, success";
            let file = dir.path().join("few.csv");
            std::fs::write(&file, format!("{header}\n1, 0, 0.033, 0.98, 1\n")).unwrap();
            let mut outlet = pylsl_outlet("Few-columns", &file);
            let output = record("Few-columns");
            outlet.kill().unwrap();
            outlet.wait().unwrap();
            let stderr = support::stderr(&output);
            assert_eq!(output.status.code(), Some(2), "{stderr}");
            let csv_error = Columns::from_header(header, "LSL stream Few-columns").unwrap_err();
            assert!(stderr.contains(&csv_error.to_string()), "{stderr}\nexpected: {csv_error}");
            assert!(!out.exists(), "a refused stream recorded {}", out.display());
        },
    );
}

#[test]
fn without_liblsl_lsl_fails_before_recording_anything_saying_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lab");
    let out = out.to_str().unwrap();
    let commands: [&[&str]; 4] = [
        &["record", "--participant", "p1", "--out", out, "--headless", "--lsl"],
        &["live", "--participant", "p1", "--out", out, "--headless", "--lsl"],
        &["record", "--participant", "p1", "--out", out, "--headless", "--lsl-openface", "OF"],
        &["live", "--participant", "p1", "--out", out, "--headless", "--lsl-openface", "OF"],
    ];
    for args in commands {
        let output = Command::new(env!("CARGO_BIN_EXE_empathic"))
            .args(args)
            .env("EMPATHIC_LIBLSL", dir.path().join("liblsl.so"))
            .output()
            .unwrap();
        let stderr = support::stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        let flag = if args.contains(&"--lsl") { "--lsl:" } else { "--lsl-openface:" };
        assert!(stderr.contains(flag) && stderr.contains("pip install pylsl"), "{stderr}");
        assert!(!Path::new(out).exists(), "{args:?} created {out}");
    }
}
