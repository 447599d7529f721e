//! Marker latency over LSL: `empathic record --lsl` records a 200-step episode at 20
//! steps a second while a pylsl inlet receives its `empathic-events`; each marker's
//! latency is when the inlet had it (pylsl's clock) minus its stamp, the moment its step
//! was shown. The issue's target: every marker within 5 ms of its step. The
//! `episode_end` marker is left out: it is stamped at the last step and sent when the
//! session is finalised, once the reactions after the episode are recorded.
//!
//! As the LSL tests do, it runs in its own network namespace (`unshare --net`, as root)
//! with only loopback up and discovery limited to this machine (`tests/python/lsl_api.cfg`),
//! and needs pylsl (`pip install pylsl`, whose liblsl it uses).

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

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
        "{} markers of a 200-step episode (its end left out) at 20 steps/s: latency median {:.3} ms, p99 {:.3} ms, \
         max {:.3} ms; {over} over the 5 ms target",
        latencies.len(),
        at(0.5),
        at(0.99),
        at(1.0)
    );
}
