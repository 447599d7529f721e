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
use empathic::session::Session;
use empathic::session::markers::session_markers;

/// Set inside the namespace, where the test body runs.
const INSIDE: &str = "EMPATHIC_LSL_TEST_NAMESPACE";

/// liblsl's configuration for the tests: discovery on this machine only, over IPv4.
const API_CONFIG: &str = "[ports]\nIPv6 = disable\n\n[multicast]\nResolveScope = machine\n\
    MachineAddresses = {127.0.0.1}\nLinkAddresses = {}\nSiteAddresses = {}\n\
    OrganizationAddresses = {}\nGlobalAddresses = {}\n";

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
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("lsl_api.cfg");
    std::fs::write(&config, API_CONFIG).unwrap();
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

#[test]
fn markers_of_an_episode_reach_a_pylsl_inlet_within_5_ms() {
    in_own_network("lsl_loopback::markers_of_an_episode_reach_a_pylsl_inlet_within_5_ms", || {
        let lsl = Lsl::load().unwrap();
        let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
        let session = Session::open(&folder).unwrap();
        let markers = session_markers(&session);
        let info = empathic::session::xdf::events_info(&session.meta).unwrap();
        let outlet = lsl.outlet(&info).unwrap();
        let mut inlet = Command::new("python3")
            .arg(python_script("lsl_markers_inlet.py"))
            .args(["empathic-events", &markers.len().to_string(), "30"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(inlet.stdout.take().unwrap()).lines();
        assert_eq!(lines.next().unwrap().unwrap(), "ready");
        let waited = Instant::now();
        while !outlet.has_consumers() && waited.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(10));
        }
        // The episode replayed ten times faster than it was shown: each marker pushed
        // when its step is due, stamped with LSL's clock at that moment.
        let zero = lsl.local_clock() + 0.5;
        let mut pushed = Vec::new();
        for (t_s, marker) in &markers {
            while lsl.local_clock() < zero + t_s / 10.0 {
                std::thread::sleep(Duration::from_micros(200));
            }
            let stamp = lsl.local_clock();
            outlet.push_strings(&[&marker.to_text()], stamp).unwrap();
            pushed.push(stamp);
        }
        let mut worst: f64 = 0.0;
        for ((_, marker), at) in markers.iter().zip(&pushed) {
            let line = lines.next().unwrap().unwrap();
            let (stamp, text, arrived): (f64, String, f64) = serde_json::from_str(&line).unwrap();
            assert_eq!(text, marker.to_text());
            assert!((stamp - at).abs() < 1e-9, "stamped {stamp}, pushed at {at}");
            worst = worst.max(arrived - at);
        }
        assert!(worst < 0.005, "a marker arrived {:.2} ms after its step", worst * 1000.0);
        let tail = lines.next().unwrap().unwrap();
        assert!(tail.contains("time_correction"), "{tail}");
        assert!(inlet.wait().unwrap().success());
        println!("{} markers, the latest {:.3} ms after its step", markers.len(), worst * 1000.0);
    });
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
