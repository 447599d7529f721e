//! Every variant of the legacy format (200 or 400 steps, with or without `Agent:` lines,
//! passengers at +6 or +2), made with our own exporter, verifies with the reward table
//! read from the file, and the table is named in the output.

use empathic::robotaxi::episode::{play, seeded_rngs};
use empathic::robotaxi::{
    Env, EpisodeConfig, MixedAgent, ObjectKind, RandomAgent, Recording, RewardConfig,
};

use crate::support::{empathic, stdout};

/// An episode of `steps` steps paying `rewards`, with or without `Agent:` lines.
fn variant(steps: u32, rewards: RewardConfig, agent_lines: bool, seed: u64) -> Recording {
    let (env_rng, agent_rng) = seeded_rngs(seed, 0);
    let env = Env::new(EpisodeConfig { steps, rewards }, env_rng);
    let mut recording = if agent_lines {
        play(env, MixedAgent::new(agent_rng))
    } else {
        play(env, RandomAgent::new(agent_rng))
    };
    if !agent_lines {
        recording.steps.iter_mut().for_each(|s| s.policy = None);
    }
    recording
}

const VARIANTS: [(u32, RewardConfig, bool); 5] = [
    (200, RewardConfig::STUDY, true),
    (400, RewardConfig::STUDY, true),
    (400, RewardConfig::STUDY, false),
    (400, RewardConfig::PILOT, false),
    (200, RewardConfig::PILOT, true),
];

#[test]
fn every_variant_yields_the_table_it_was_made_with() {
    for (seed, (steps, rewards, agent_lines)) in (0..).zip(VARIANTS) {
        let recording = variant(steps, rewards, agent_lines, seed);
        let text = recording.to_legacy_text();
        let read = Recording::parse(&text).unwrap();
        let found = read.rewards_read();
        for kind in ObjectKind::ALL {
            if found.read_at[kind.index()].is_some() {
                assert_eq!(found.rewards.reward(kind), rewards.reward(kind), "{steps} {kind}");
            }
        }
        assert!(found.read_at.iter().any(Option::is_some), "the bus entered something");
        assert_eq!(found.conflicts, vec![]);
    }
}

#[test]
fn verify_passes_every_variant_and_names_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let paths: Vec<String> = (0..)
        .zip(VARIANTS)
        .map(|(seed, (steps, rewards, agent_lines))| {
            let path = dir.path().join(format!("variant-{seed}.record"));
            let recording = variant(steps, rewards, agent_lines, seed);
            std::fs::write(&path, recording.to_legacy_text()).unwrap();
            path.display().to_string()
        })
        .collect();
    let mut args = vec!["robotaxi", "verify"];
    args.extend(paths.iter().map(String::as_str));
    let output = empathic(&args);
    let text = stdout(&output);
    assert!(output.status.success(), "{text}");
    assert!(text.ends_with("total: 5 files, 1600 transitions, 0 violations, 0 unreadable\n"));
    assert!(text.contains("rewards: passenger +2 (file line"), "{text}");
    assert!(text.contains("rewards: passenger +6 (file line"), "{text}");
    args.push("--json");
    let json = stdout(&empathic(&args));
    let first: serde_json::Value = serde_json::from_str(json.lines().next().unwrap()).unwrap();
    assert_eq!(first["rewards"]["roadblock"], -1, "{first}");
    assert!(first["rewards"]["source"][0].as_str().unwrap().starts_with("file line"));
}

#[test]
fn a_type_paying_two_amounts_is_named_with_both_lines() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mixed-up.record");
    let text = Recording::parse(&variant(400, RewardConfig::STUDY, true, 3).to_legacy_text())
        .unwrap()
        .to_legacy_text();
    let recording = Recording::parse(&text).unwrap();
    let passengers: Vec<usize> = recording
        .steps
        .windows(2)
        .filter(|p| p[0].field.object_at(p[1].field.bus().head) == Some(ObjectKind::Passenger))
        .map(|p| p[1].line)
        .collect();
    assert!(passengers.len() >= 2, "{passengers:?}");
    // Make the second passenger pay +2: the `R=` line follows the 8 field rows.
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let reward_line = passengers[1] + 8;
    assert_eq!(lines[reward_line - 1], "R=6");
    lines[reward_line - 1] = "R=2".to_owned();
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let output = empathic(&["robotaxi", "verify", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    let expected = format!(
        "entering a passenger pays 6 at line {} but 2 at line {}",
        passengers[0], passengers[1]
    );
    assert!(stdout(&output).contains(&expected), "{}", stdout(&output));
    let given = empathic(&[
        "robotaxi",
        "verify",
        path.to_str().unwrap(),
        "--rewards",
        "passenger=6,roadblock=-1,parked-car=-5",
    ]);
    assert!(stdout(&given).contains("rewards: passenger +6 (option), roadblock -1 (option)"));
}

#[test]
fn a_bad_reward_option_is_explained() {
    let output = empathic(&["robotaxi", "verify", "x.record", "--rewards", "taxi=6"]);
    assert_eq!(output.status.code(), Some(2));
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(message.contains("\"taxi\" is not an object type"), "{message}");
}
