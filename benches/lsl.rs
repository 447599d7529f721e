//! LSL, measured on this machine through pylsl's liblsl.
//!
//! - Marker latency: `empathic record --lsl` records a 200-step episode at 20 steps a
//!   second while a pylsl inlet receives its `empathic-events`; each marker's latency is
//!   when the inlet had it (pylsl's clock) minus its stamp, the moment its step was
//!   shown. The issue's target: every marker within 5 ms of its step. The `episode_end`
//!   marker is left out: it is stamped at the last step and sent when the session is
//!   finalised, once the reactions after the episode are recorded.
//! - OpenFace over LSL: a pylsl outlet pushes 600 OpenFace rows at 30 a second (their
//!   own pace, as OpenFace writes them) while `empathic record --lsl-openface` records
//!   them: the rows recorded of those pushed, the dropped rows and the clock offset's
//!   spread the session stores.
//!
//! As the LSL tests do, it runs in its own network namespace (`unshare --net`, as root)
//! with only loopback up and discovery limited to this machine (`tests/python/lsl_api.cfg`),
//! and needs pylsl (`pip install pylsl`, whose liblsl it uses).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use empathic::session::Session;
use empathic::session::format::ClockSetting;

const INSIDE: &str = "EMPATHIC_LSL_BENCH_NAMESPACE";

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os(INSIDE).is_none() {
        let status = Command::new("unshare")
            .args(["--net", "--", "sh", "-c", "ip link set lo up && exec \"$@\"", "sh"])
            .arg(std::env::current_exe().expect("the bench's own path"))
            .env(INSIDE, "1")
            .env("LSLAPICFG", root.join("tests/python/lsl_api.cfg"))
            .status()
            .expect("unshare (util-linux) runs");
        std::process::exit(status.code().unwrap_or(1));
    }
    marker_latency(root);
    openface_rows(root);
}

fn marker_latency(root: &Path) {
    let mut inlet = Command::new("python3")
        .arg(root.join("tests/python/lsl_inlet.py"))
        .args(["120", "1", "empathic-events"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let lines = BufReader::new(inlet.stdout.take().expect("its output"));
    let out = tempfile::tempdir().expect("a temporary folder");
    let out = out.path().join("lab");
    let record = Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(["record", "--participant", "bench", "--headless", "--pace", "20"])
        .args(["--tail", "0", "--lsl", "--lsl-wait", "60", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .spawn()
        .expect("empathic runs");
    let mut latencies: Vec<f64> = lines
        .lines()
        .map_while(Result::ok)
        .filter_map(|line| {
            let (_, stamp, text, arrived): (String, f64, [String; 1], f64) =
                serde_json::from_str(&line).ok()?;
            let ended = text[0].starts_with(r#"{"event":"episode_end""#);
            (!ended).then_some((arrived - stamp) * 1000.0)
        })
        .collect();
    assert!(inlet.wait().expect("the inlet ends").success(), "the inlet missed the end");
    assert!(record.wait_with_output().expect("empathic ends").status.success());
    latencies.sort_by(f64::total_cmp);
    let at = |share: f64| latencies[((latencies.len() - 1) as f64 * share).round() as usize];
    let over = latencies.iter().filter(|&&ms| ms > 5.0).count();
    println!(
        "{} markers of a 200-step episode (its end left out) at 20 steps/s: latency median \
         {:.3} ms, p99 {:.3} ms, max {:.3} ms; {over} over the 5 ms target",
        latencies.len(),
        at(0.5),
        at(0.99),
        at(1.0)
    );
}

fn openface_rows(root: &Path) {
    const ROWS: usize = 600;
    let scratch = tempfile::tempdir().expect("a temporary folder");
    let csv = std::fs::read_to_string(root.join("sessions/sim-00-mixed-seed2020/openface.csv"))
        .expect("the bundled session's OpenFace CSV");
    let lines: Vec<&str> = csv.lines().take(ROWS + 1).collect();
    let rows = scratch.path().join("rows.csv");
    std::fs::write(&rows, lines.join("\n") + "\n").expect("a scratch file");
    let mut outlet = Command::new("python3")
        .arg(root.join("tests/python/lsl_openface_outlet.py"))
        .arg("OpenFace-bridge")
        .arg(&rows)
        .args(["30", "60"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let out = scratch.path().join("lab");
    // 24 s of episode: the 20 s of rows and the outlet's connecting.
    let record = Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(["record", "--participant", "bench", "--headless", "--pace", "20"])
        .args(["--steps", "480", "--tail", "1", "--lsl-openface", "OpenFace-bridge", "--out"])
        .arg(&out)
        .output()
        .expect("empathic runs");
    let said = String::from_utf8_lossy(&record.stdout);
    assert!(record.status.success(), "{said}{}", String::from_utf8_lossy(&record.stderr));
    let pushed = BufReader::new(outlet.stdout.take().expect("its output"))
        .lines()
        .next()
        .and_then(Result::ok)
        .unwrap_or_default();
    assert!(outlet.wait().expect("the outlet ends").success(), "{pushed}");
    let dir: PathBuf = std::fs::read_dir(&out)
        .expect("the sessions folder")
        .map_while(Result::ok)
        .map(|entry| entry.path())
        .find(|path| path.is_dir())
        .expect("the session recorded");
    let session = Session::open(&dir).expect("the session opens");
    let spread = match &session.meta.clock {
        ClockSetting::Estimated { segments } => segments.first().map(|s| s.spread_s * 1000.0),
        ClockSetting::Given { .. } => None,
    };
    let lsl_status = said.lines().rev().find_map(|line| {
        line.split("; ").find(|note| note.starts_with("LSL stream")).map(str::to_owned)
    });
    println!(
        "OpenFace over LSL, {pushed} rows at 30/s: {} recorded by `record --lsl-openface`, \
         clock offset spread {} ms; last status: {}",
        session.frame_count(),
        spread.map_or_else(|| "-".to_owned(), |s| format!("{s:.3}")),
        lsl_status.unwrap_or_else(|| "none".to_owned())
    );
}
