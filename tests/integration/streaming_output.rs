//! `empathic features`, `predict`, `session check` and `session export` read their CSVs a
//! line at a time; what they print is byte for byte what the whole-file readers printed
//! before. The digests below are the SHA-256 of the standard output (or the files
//! written) of the build of main at 95f7627 (whole-file readers, where `--model` was
//! still called `--checkpoint`; its session readers are main's until b59a313), run as
//! each case says (`empathic ARGS | sha256sum`).

use std::path::{Path, PathBuf};

use sha2::{Digest as _, Sha256};

use crate::support::{self, empathic, stderr};

const MODEL: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/models/bundled-cohort/final_0.safetensors");

/// The bundled sessions' OpenFace CSVs, with the digests of `features --stride 1`,
/// `features --stride 5` and `predict --model MODEL` on each.
const BUNDLED: [(&str, [&str; 3]); 9] = [
    (
        "sim-00-mixed-seed2020",
        [
            "78fce2802bf8afda77f37d50cf243b1c199894a2c2599566390e29eee049e183",
            "d6198bed5ce9dbbd32c5309459b3fffabfbd3a0f1800601662aa30e0432966b1",
            "08546bc8360de0d1d80277b2924cea29c6c26f3fe81dc8d88723141a107401a7",
        ],
    ),
    (
        "sim-00-mixed-seed2021",
        [
            "89bf942cb675ab610ecdbf93bc3d0b30ce91815abb2e220481d07c4bb770317b",
            "890a6cb99f09805cb526bca8adaa030d77205dd31fcec84bdb0e522b48244c28",
            "939a9bccadddc48ccf6277788a2196c3a38ff267abceafe785984f3536a3d4c3",
        ],
    ),
    (
        "sim-00-mixed-seed2022",
        [
            "f7237844edea4ce016e980b3e16ba61eabe408291ae8f328fa501712826aac4b",
            "6d98e80ba03293c7ceb4121788932c081ab07ebdbf5cf594eb9df3e01ec8c674",
            "a2e184a1edcbdf2d8c9a0a3e065610f35c1ed948c3a75630437f0ff9924a0cae",
        ],
    ),
    (
        "sim-01-mixed-seed2020",
        [
            "7002f18d8a431d34226037a8f00e3b28bd36487cf58d82ac45acfdf1c44b9710",
            "4fafc5f82096050c8723db02104350191aeb616febf9e905b86882bf6d527f80",
            "84638ee7442c12a3c28f763dd3591510d25f3be0ed0479e971164d7cd4b9bf9f",
        ],
    ),
    (
        "sim-01-mixed-seed2021",
        [
            "539bf164ac1f0b4d2911de6cf83511da93dfafccf4ccba5adc6151c94e411d56",
            "ab1f72fd4c543bf4adca30e74ee3a8d3f01fe2e6a9623fecb3aff0dd587a8a02",
            "06ff1c60b561a5ab99ba638257e23bf0e14b8f7cc3f509495bc9fe091f77f9e4",
        ],
    ),
    (
        "sim-01-mixed-seed2022",
        [
            "04309abccd16e36ed4e8dca3072d63ba16e60dd4de17e9d7ed415cc395918247",
            "191d1d8d61c569e510f0b465b1e7223d843ffae6b04d5540dcf96efdc692980e",
            "7dd8476b527ade76a7e2136de31330c20404ce46b356caf52f86eca81ed0a4fd",
        ],
    ),
    (
        "sim-02-mixed-seed2020",
        [
            "bf8cf7b70ea34d835d6d5daded29b1507939b84e5251fddda0dc82c0acd68c4b",
            "27d0a715c7a6ec54c2a4af2c7171447b888bd5da3111c626e08852261a2a67e0",
            "63d5da6a1f4774cd6ee81a92fa55ef1ad03191482d6608e9554b2f461b696336",
        ],
    ),
    (
        "sim-02-mixed-seed2021",
        [
            "d6737907861487e1541d01c5d751d7c3b37dc2605ef362844e23c9b2d47f137f",
            "ed0c8df916ee8fb22ae84405b747885e2beb759f352f072db855275e43f17b04",
            "4ec9cf3c3a3793d6c420c64bbdcf3fb946ba671bb1c47f48903ebce0adc29b20",
        ],
    ),
    (
        "sim-02-mixed-seed2022",
        [
            "22979858162279a9419c49190b4d1a8f5a993727d5e811c3475b2041bcff9e8f",
            "c6e3d55daa51ee1f84e80ec5b00519ec58e192e42619e90e3334a490504c6975",
            "ccf091ba8011376b480d3806174a6ac5c68bb12536a9e6f9a3d3b7adca0f1bdd",
        ],
    ),
];

/// The reference's real OpenFace CSVs, with the digests of `features --stride 1`,
/// `features --stride 5` and `predict --model best_model.pth` on each.
const REFERENCE: [(&str, [&str; 3]); 2] = [
    (
        "facsvatar_demo",
        [
            "d435cd68893008b3318ba69c22ffd49f2bab1c49468ff73ac76636e05ce3291e",
            "528a186452d0c9b22f2789c5d0fb47393240d75e276576bdfb602bf318068911",
            "590764d07bff2e23330e8692c8c79a8ff17121339a26056baf3cc5fd5d752bbd",
        ],
    ),
    (
        "pyfeat_test",
        [
            "7d050125ef998f2d3368d0a652c6d373a7de511d9cb72e52a01b82bea7e9f09c",
            "888706735c1a26a9c76ec26526c67977821beb4a9801fba8e8a6ee015648616e",
            "32b51631a3c52d1187c3c2056d330d5b2f87b026329cf5e39cee490402ed216c",
        ],
    ),
];

/// `predict --model MODEL` on the rows of all the bundled sessions in one file
/// (1,790 windows: the network runs in two passes of up to 1,024 windows).
const JOINED_PREDICT: &str = "67efb218ade3837047adce8a5adb3d7dcde9933e30766848441ca040955c734a";

fn digest(args: &[&str]) -> String {
    let output = empathic(args);
    assert!(output.status.success(), "{args:?}: {}", stderr(&output));
    format!("{:x}", Sha256::digest(&output.stdout))
}

fn check_outputs(csv: &Path, checkpoint: &Path, want: [&str; 3]) {
    let csv = csv.to_str().unwrap();
    let checkpoint = checkpoint.to_str().unwrap();
    let runs: [&[&str]; 3] = [
        &["features", csv, "--stride", "1"],
        &["features", csv, "--stride", "5"],
        &["predict", "--model", checkpoint, csv],
    ];
    for (args, want) in runs.into_iter().zip(want) {
        assert_eq!(digest(args), want, "{args:?}");
    }
}

fn bundled_csv(session: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions").join(session).join("openface.csv")
}

#[test]
fn bundled_sessions_print_what_the_whole_file_readers_printed() {
    for (session, want) in BUNDLED {
        check_outputs(&bundled_csv(session), Path::new(MODEL), want);
    }
}

#[test]
fn predictions_over_several_forward_passes_are_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let joined = dir.path().join("joined.csv");
    let mut text = String::new();
    for (i, (session, _)) in BUNDLED.iter().enumerate() {
        let csv = std::fs::read_to_string(bundled_csv(session)).unwrap();
        let skip = usize::from(i > 0);
        for line in csv.lines().skip(skip) {
            text.push_str(line);
            text.push('\n');
        }
    }
    std::fs::write(&joined, text).unwrap();
    assert_eq!(digest(&["predict", "--model", MODEL, joined.to_str().unwrap()]), JOINED_PREDICT);
}

#[test]
fn reference_recordings_print_what_the_whole_file_readers_printed() {
    let Some(reference) = support::authors_data() else { return };
    for (name, want) in REFERENCE {
        let csv = reference.join(format!("openface/{name}.csv"));
        check_outputs(&csv, &reference.join("best_model.pth"), want);
    }
}

/// What `session check` (text and JSON) and `session export` (features, windows, XDF)
/// wrote on the bundled sessions with the whole-file readers (run in the crate's folder
/// as each case says).
const BUNDLED_CHECK: [&str; 2] = [
    "2869c1873d8a444db60d894ecec5ca596979a92e4c526fc77811c8f98a3cd302",
    "b957019c776142a987674b20096911125efb16f41e4c32b3f2c1d20b44fd23fb",
];
const BUNDLED_EXPORT: [&str; 3] = [
    "377750befeb0458e4cbc505b83f63bcc31bfd141bedbae3c7cffafced4ef5177",
    "f5efb46c58bc253948d5d22ad75650ecbb527657dd7793bb488eeb0bb6c53386",
    "337d63b7055ba3abc224d3bbfe034249a1489a75c7438a4aa4ac2c91ab0ca112",
];

/// The same for [`live_session`]: arrival times with a spread, lines marked bad, a
/// final file, OpenFace restarted once.
const LIVE_CHECK: [&str; 2] = [
    "9e5d63223e8d6dfca427bb429f6a54453565d87fe0cee3fc2cb91fc469ab44c0",
    "6b662852782ebd4eaa7144ca6c0d79ff09cdf5bac2ad390ece2032af992ba114",
];
const LIVE_EXPORT: [&str; 3] = [
    "cd390be92d49da031a7cfb297ca47e8d9781a24437ce46b13051fdad669a5d0e",
    "b7d3169364cfc87837ad3b3c1d5b5e45470b50cb08a98923b47bd9599056a3b6",
    "86edd9a99a19a4c7e1af0e286f17a3ac79c2d116c371a65108f4ab3fe0e168bf",
];

fn digest_in(dir: &Path, args: &[&str]) -> String {
    let output = support::empathic_in(dir, args);
    assert!(output.status.success(), "{args:?}: {}", stderr(&output));
    format!("{:x}", Sha256::digest(&output.stdout))
}

fn file_digest(path: &Path) -> String {
    format!("{:x}", Sha256::digest(std::fs::read(path).unwrap()))
}

/// `session check` of `sessions` and `session export` of `session` (folders named
/// relative to `dir`) against the digests of what the whole-file readers wrote.
fn check_session_outputs(
    dir: &Path,
    (sessions, session): (&str, &str),
    check: [&str; 2],
    export: [&str; 3],
) {
    for (json, want) in [false, true].into_iter().zip(check) {
        let mut args = vec!["session", "check", sessions];
        if json {
            args.insert(2, "--json");
        }
        assert_eq!(digest_in(dir, &args), want, "{args:?}");
    }
    let out = tempfile::tempdir().unwrap();
    let files = ["features.csv", "windows.csv", "session.xdf"].map(|f| out.path().join(f));
    let [features, windows, xdf] = files.each_ref().map(|f| f.to_str().unwrap());
    let args =
        ["session", "export", session, "--features", features, "--windows", windows, "--xdf", xdf];
    let output = support::empathic_in(dir, &args);
    assert!(output.status.success(), "{args:?}: {}", stderr(&output));
    for (file, want) in files.iter().zip(export) {
        assert_eq!(file_digest(file), want, "{}", file.display());
    }
}

#[test]
fn session_check_and_export_print_what_the_whole_file_readers_printed() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let names = ("sessions", "sessions/sim-00-mixed-seed2020");
    check_session_outputs(crate_dir, names, BUNDLED_CHECK, BUNDLED_EXPORT);
}

/// A live recording as `record` writes it, in `parent/live` (a fixed place, so that
/// another build can be run on it): 40 steps at 2 steps/s watched by a simulated
/// person, lines arriving 5 to 83 ms late, every 37th marked bad, OpenFace's final
/// file of the first run, and a second run after OpenFace restarted.
fn live_session(parent: &Path) -> PathBuf {
    use empathic::reactions::observer::{Difficulty, Population, simulate};
    use empathic::reactions::openface::parse_csv;
    use empathic::robotaxi::EpisodeConfig;
    use empathic::robotaxi::episode::{observer_timeline, steady_step_times};
    use empathic::session::Recorder;
    use empathic::session::format::{ClockSetting, EndNote, ReactionOrigin, SessionMeta, Status};
    use empathic::session::plan::ShownEpisode;
    use empathic::study::protocol::StudyAgent;

    let folder = parent.join("live");
    let _ = std::fs::remove_dir_all(&folder);
    std::fs::create_dir_all(&folder).unwrap();
    let config = EpisodeConfig { steps: 40, ..EpisodeConfig::STUDY };
    let shown = ShownEpisode::play(StudyAgent::Mixed, 1, config);
    let clock = ClockSetting::Estimated { segments: Vec::new() };
    let meta = SessionMeta::new("p1", &shown, ReactionOrigin::Stdin, clock);
    let mut recorder = Recorder::create(&folder, "p1-e1", meta).unwrap();
    let times = steady_step_times(shown.recording.steps.len(), 2.0);
    for step in shown.timeline_steps(&times, None) {
        recorder.step(&step).unwrap();
    }
    let person = Population::new(1, Difficulty::Easy).person(0);
    let csv = simulate(&person, &observer_timeline(&shown.recording, &times), 0).csv;
    let frames = parse_csv(csv.as_bytes(), "sim").unwrap().frames;
    let half = frames.len() / 2;
    for (run, offset_s) in [(0, -3.0), (1, 7.5)] {
        let mut lines = csv.lines();
        recorder.header(lines.next().unwrap(), 0.0).unwrap();
        let rows = lines.zip(&frames).enumerate().skip(run * half).take(half + run * half);
        for (i, (line, frame)) in rows {
            let latency_s = 0.005 + 0.013 * (i % 7) as f64;
            let arrival = frame.timestamp + offset_s + latency_s;
            if i % 37 == 0 {
                recorder.bad_line(line, arrival).unwrap();
            } else {
                recorder.frame(line, arrival, frame.timestamp).unwrap();
            }
        }
        if run == 0 {
            recorder.final_file(csv.as_bytes()).unwrap();
            recorder.restart_reactions().unwrap();
        }
    }
    let end = EndNote { reason: "finished".to_owned(), steps: 40, total: 0 };
    recorder.finish(Status::Complete, end, None).unwrap();
    folder
}

#[test]
fn a_live_session_checks_and_exports_as_with_the_whole_file_readers() {
    let parent = Path::new(env!("CARGO_TARGET_TMPDIR")).join("streaming-output");
    let folder = live_session(&parent);
    check_session_outputs(&folder, ("p1-e1", "p1-e1"), LIVE_CHECK, LIVE_EXPORT);
}
