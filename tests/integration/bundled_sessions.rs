//! The bundled cohort in `sessions/` regenerates byte for byte with the command its
//! README gives, and is usable as it is.

use crate::support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use empathic::reactions::features::Stride;
use empathic::session::SessionSet;
use support::{empathic, stderr, stdout};

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions")
}

/// Every file under `root` but the README and the sorting task's folder, by relative path.
fn files(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut folders = vec![root.to_owned()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                if path != root.join("sorting") {
                    folders.push(path);
                }
            } else if path.file_name().is_some_and(|n| n != "README.md") {
                let relative = path.strip_prefix(root).unwrap().to_owned();
                out.insert(relative, std::fs::read(&path).unwrap());
            }
        }
    }
    out
}

#[test]
fn the_bundled_cohort_regenerates_byte_for_byte() {
    let readme = std::fs::read_to_string(bundled().join("README.md")).unwrap();
    let args = "simulate cohort --persons 3 --played 3 --seed 2020 --steps 40 \\\n    --population-seed 2020 --difficulty easy --out sessions";
    assert!(readme.contains(args), "the README gives the command this test runs");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sessions");
    let mut command: Vec<&str> = args.split_whitespace().filter(|w| *w != "\\").collect();
    command.pop();
    command.push(out.to_str().unwrap());
    let output = empathic(&command);
    assert!(output.status.success(), "{}", stderr(&output));
    let (committed, regenerated) = (files(&bundled()), files(&out));
    assert_eq!(committed.keys().collect::<Vec<_>>(), regenerated.keys().collect::<Vec<_>>());
    for (path, bytes) in &committed {
        assert!(
            regenerated[path] == *bytes,
            "{} differs from a fresh run; regenerate sessions/ as its README says",
            path.display()
        );
    }
}

#[test]
fn the_bundled_cohort_checks_clean_and_has_training_data() {
    let output = empathic(&["session", "check", bundled().to_str().unwrap()]);
    assert!(output.status.success(), "{}", stdout(&output));
    assert!(stdout(&output).ends_with(
        "9 sessions of 3 participants: 9 readable (9 usable for training, 0 not), 0 unreadable\n"
    ));
    let set = SessionSet::open(&[bundled()]).unwrap();
    let groups = set.by_participant();
    assert_eq!(groups.keys().copied().collect::<Vec<_>>(), ["sim-00", "sim-01", "sim-02"]);
    assert!(groups.values().all(|sessions| sessions.len() == 3));
    let (episodes, skipped) = set.training_episodes(Stride::DEFAULT);
    assert!(skipped.is_empty(), "{skipped:?}");
    assert_eq!(episodes.len(), 9);
    for episode in &episodes {
        assert!(episode.simulated);
        assert!(episode.events.len() >= 5, "{}", episode.session);
        assert!(episode.events.iter().all(|e| e.reaction_s.is_some() && e.object.is_some()));
        assert!(episode.annotations.as_ref().is_some_and(|a| !a.intervals.is_empty()));
        // 1001 rows at stride 5.
        assert_eq!(episode.frames.len(), 201, "{}", episode.session);
        let times: Vec<f64> = episode.frames.iter().map(|f| f.timestamp).collect();
        assert!(times.windows(2).all(|w| w[0] < w[1]));
        let rewards = episode.placed_rewards();
        assert_eq!(rewards.len(), episode.events.len());
        assert!(rewards.iter().all(|&(t, v)| t >= 0.0 && v != 0.0));
        // Only the reaction to a pickup at the very last step can fall after the frames.
        let last = times[times.len() - 1];
        assert!(rewards.iter().filter(|&&(t, _)| t > last).count() <= 1, "{}", episode.session);
    }
}

#[test]
fn the_bundled_cohort_feeds_the_mapping() {
    let set = SessionSet::open(&[bundled()]).unwrap();
    let (cohort, skipped) = set.mapping_cohort(Stride::DEFAULT);
    assert!(skipped.is_empty(), "{skipped:?}");
    assert_eq!(cohort.stride, 5);
    assert_eq!(cohort.episodes.len(), 9);
    let keys = cohort.keys();
    assert_eq!(keys[0].subject, "sim-00");
    assert_eq!(keys[0].episode, "sim-00-mixed-seed2020");
    let samples = cohort.samples(empathic::mapping::config::WindowSpec::REFERENCE);
    for episode in &samples.episodes {
        // Episode 2021 ends on a pickup: a late reaction to it has no frames.
        let ends_on_a_pickup = episode.key.episode.ends_with("seed2021");
        assert!(episode.dropped_events <= usize::from(ends_on_a_pickup), "{:?}", episode.key);
        assert!(episode.samples.iter().all(|s| s.fau.len() == 13 * 35 && s.annotations.is_some()));
    }
    let total: usize = samples.episodes.iter().map(|e| e.samples.len() + e.dropped_events).sum();
    assert_eq!(total, 3 * 27, "every reward of the three episodes (27), for each person");
}

#[test]
fn the_bundled_checkpoint_was_trained_on_these_sessions_as_they_are() {
    use empathic::mapping::checkpoint::{BUNDLED_PATH, Checkpoint};
    use empathic::mapping::run::RunSpec;

    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join(BUNDLED_PATH);
    let recorded: RunSpec =
        serde_json::from_str(&std::fs::read_to_string(folder.join("run.json")).unwrap()).unwrap();
    let (cohort, _) = SessionSet::open(&[bundled()]).unwrap().mapping_cohort(Stride::DEFAULT);
    let current = RunSpec::new(&cohort, recorded.settings.clone());
    assert_eq!(
        serde_json::to_value(&current).unwrap(),
        serde_json::to_value(&recorded).unwrap(),
        "retrain {BUNDLED_PATH} with the command in models/README.md"
    );
    assert_eq!(recorded.settings.max_epochs, 100);
    assert_eq!(recorded.settings.patience, None);
    let readme = std::fs::read_to_string(folder.join("../README.md")).unwrap();
    assert!(readme.contains(&format!("rm -r {BUNDLED_PATH}")), "{readme}");
    let bundled = Checkpoint::bundled().unwrap();
    assert_eq!(bundled.meta.data.as_ref(), Some(&recorded.data));
}

/// Whether this test may hide the clone from a process: a mount namespace needs root.
fn can_hide_the_clone() -> bool {
    std::process::Command::new("unshare")
        .args(["--mount", "true"])
        .output()
        .is_ok_and(|output| output.status.success())
}

#[test]
fn a_copied_binary_opens_observe_from_the_root_folder_with_the_clone_out_of_sight() {
    if !can_hide_the_clone() {
        let required = std::env::var("CI").is_ok_and(|ci| ci == "true");
        assert!(!required, "`unshare --mount` (root) is required here to hide the clone");
        eprintln!("skipped: hiding the clone needs `unshare --mount` (run as root)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let binary = dir.path().join("empathic");
    std::fs::copy(env!("CARGO_BIN_EXE_empathic"), &binary).unwrap();
    let (empty, home) = (dir.path().join("empty"), dir.path().join("home"));
    std::fs::create_dir(&empty).unwrap();
    // The clone the binary was built in is covered by an empty folder for this process
    // alone; the binary then runs from `/`, as on a lab machine it was copied to.
    let script = format!(
        "mount --bind {} {} && cd / && exec {} render --view observe --size 80x24",
        empty.display(),
        env!("CARGO_MANIFEST_DIR"),
        binary.display()
    );
    let output = std::process::Command::new("unshare")
        .args(["--mount", "--propagation", "private", "sh", "-c", &script])
        .env("HOME", &home)
        .env_remove("XDG_CACHE_HOME")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let frame = stdout(&output);
    assert!(frame.contains("Observe"), "{frame}");
    assert!(frame.contains("SIMULATED"), "{frame}");
    assert!(home.join(".cache/empathic").is_dir(), "the bundled data is unpacked in the cache");
}
