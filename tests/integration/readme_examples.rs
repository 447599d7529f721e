//! The examples of the README and of the pages in docs/, run in order as a new user would
//! on a fresh clone, so the documentation cannot drift from the tool. The rule, stated in
//! the README's "Examples run as written": in each page of [`PAGES`], every
//! ```` ```sh ```` block after the line [`START`] is run, command by command, in one
//! scratch folder holding the clone's bundled data, the authors' data as `authors/`,
//! `webcam.csv` a copy of a real OpenFace CSV and `target/release/openface-double` the
//! built OpenFace test double; `cargo run --release --` and `empathic` are the built
//! binary. A block marked just before with `<!-- readme-test: skip (why) -->`
//! is not run; one marked `<!-- readme-test: append ARGS (why) -->` runs its commands with
//! ARGS added. A ```` ```toml ```` block whose first line is `# NAME: ...` is written to
//! NAME (a study file is checked as `study run` reads it). Anything else fails the test.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support;

/// The pages whose examples run, in this order (each may use what the ones before made).
const PAGES: [&str; 10] = [
    "README.md",
    "docs/application.md",
    "docs/robotaxi.md",
    "docs/reactions.md",
    "docs/mapping.md",
    "docs/robot-sorting.md",
    "docs/sessions.md",
    "docs/experiments.md",
    "docs/online.md",
    "docs/benchmarks.md",
];
/// The line after which a page's blocks are examples.
const START: &str = "<!-- readme-test: the examples below run in order -->";
/// A command running longer than this is reported as hanging.
const PATIENCE: Duration = Duration::from_secs(300);

/// What the marker before a block asks for.
#[derive(Debug, Clone, PartialEq)]
enum Directive {
    Run,
    Skip,
    Append(String),
}

/// One fenced block of the README after [`START`].
#[derive(Debug)]
enum Block {
    Shell { directive: Directive, commands: Vec<(usize, String)> },
    File { name: String, text: String },
}

/// The marker on `line` (1-based, for messages), if it is one.
fn directive(page: &str, text: &str, line: usize) -> Option<Directive> {
    let body = text.trim().strip_prefix("<!-- readme-test:")?.strip_suffix("-->")?.trim();
    let (what, _) = body
        .split_once('(')
        .filter(|(_, reason)| reason.trim_end().strip_suffix(')').is_some_and(|r| !r.is_empty()))
        .unwrap_or_else(|| panic!("{page} line {line}: a readme-test marker needs a (reason)"));
    Some(match what.trim().split_once(' ') {
        None if what.trim() == "skip" => Directive::Skip,
        Some(("append", args)) => Directive::Append(args.trim().to_owned()),
        _ => panic!("{page} line {line}: unknown readme-test marker {text:?}"),
    })
}

/// The commands of a shell block: continuation lines joined, comments dropped, each
/// naming the binary as `empathic`.
fn commands(page: &str, lines: &[(usize, &str)]) -> Vec<(usize, String)> {
    let mut commands = Vec::new();
    let mut pending: Option<(usize, String)> = None;
    for &(number, line) in lines {
        let (first, mut text) = pending.take().unwrap_or((number, String::new()));
        let code = line.split(" #").next().unwrap_or_default().trim();
        if text.is_empty() && (code.is_empty() || code.starts_with('#')) {
            continue;
        }
        let continued = code.strip_suffix('\\');
        text.push_str(continued.unwrap_or(code).trim());
        text.push(' ');
        if continued.is_some() {
            pending = Some((first, text));
            continue;
        }
        let text = text.trim();
        let command = text
            .strip_prefix("cargo run --release --")
            .map(|rest| format!("empathic{rest}"))
            .or_else(|| text.starts_with("empathic ").then(|| text.to_owned()))
            .unwrap_or_else(|| {
                panic!(
                    "{page} line {first}: {text:?} is not an empathic command; mark its block \
                     <!-- readme-test: skip (why) -->"
                )
            });
        commands.push((first, command));
    }
    assert!(pending.is_none(), "{page}: a shell block ends with a continued line");
    commands
}

/// The README's blocks after [`START`], in order.
fn blocks(page: &str, readme: &str) -> Vec<Block> {
    let lines: Vec<(usize, &str)> = readme.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
    let start = lines
        .iter()
        .position(|(_, l)| l.trim() == START)
        .unwrap_or_else(|| panic!("{page}: no line {START:?} before the examples"));
    let mut blocks = Vec::new();
    let mut marker = None;
    let mut index = start + 1;
    while index < lines.len() {
        let (number, line) = lines[index];
        index += 1;
        if let Some(found) = directive(page, line, number) {
            marker = Some((number, found));
            continue;
        }
        let Some(language) = line.strip_prefix("```") else {
            if let Some((marked, _)) = marker.as_ref().filter(|_| !line.trim().is_empty()) {
                panic!("{page} line {marked}: a readme-test marker belongs just before a block");
            }
            continue;
        };
        let end = lines[index..]
            .iter()
            .position(|(_, l)| l.starts_with("```"))
            .unwrap_or_else(|| panic!("{page} line {number}: the block is never closed"))
            + index;
        let body = &lines[index..end];
        index = end + 1;
        let directive = marker.take().map(|(_, d)| d);
        match language.trim() {
            "sh" => blocks.push(Block::Shell {
                directive: directive.unwrap_or(Directive::Run),
                commands: commands(page, body),
            }),
            "toml" => {
                assert!(directive.is_none(), "{page} line {number}: toml blocks are not marked");
                let name = body
                    .first()
                    .and_then(|(_, l)| l.strip_prefix("# "))
                    .and_then(|l| l.split_once(':'))
                    .map_or_else(
                        || panic!("{page} line {number}: a toml block starts `# NAME: ...`"),
                        |(name, _)| name.trim().to_owned(),
                    );
                let text = body.iter().flat_map(|(_, l)| [*l, "\n"]).collect();
                blocks.push(Block::File { name, text });
            }
            _ => assert!(
                directive.is_none(),
                "{page} line {number}: only sh blocks take a readme-test marker"
            ),
        }
    }
    blocks
}

/// Copies a folder of the clone (files and folders only).
fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// A scratch folder shaped like a fresh clone, with the authors' data as `authors/` in it,
/// and a folder holding the binary under its name.
fn fresh_clone(root: &Path, reference: &Path) -> (PathBuf, PathBuf) {
    let repository = Path::new(env!("CARGO_MANIFEST_DIR"));
    let clone = root.join("empathic");
    for folder in ["sessions", "models", "themes"] {
        copy_tree(&repository.join(folder), &clone.join(folder));
    }
    std::fs::copy(reference.join("openface/facsvatar_demo.csv"), clone.join("webcam.csv")).unwrap();
    std::os::unix::fs::symlink(reference, clone.join("authors")).unwrap();
    let bin = root.join("bin");
    std::fs::create_dir(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_empathic"), bin.join("empathic")).unwrap();
    // What `cargo build --release --bin openface-double` leaves in a clone.
    let release = clone.join("target/release");
    std::fs::create_dir_all(&release).unwrap();
    let double = env!("CARGO_BIN_EXE_openface-double");
    std::os::unix::fs::symlink(double, release.join("openface-double")).unwrap();
    (clone, bin)
}

/// Runs one example command in the clone with bash (globs, braces, redirections) and
/// fails the test naming its page and line unless it succeeds in time.
fn run(clone: &Path, bin: &Path, page: &str, line: usize, command: &str) {
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let log_path = clone.parent().unwrap().join("command.log");
    let log = std::fs::File::create(&log_path).unwrap();
    let mut child = Command::new("bash")
        .args(["-c", command])
        .current_dir(clone)
        .env("PATH", path)
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > PATIENCE {
            let _ = child.kill();
            panic!("{page} line {line}: `{command}` still runs after {PATIENCE:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let said = std::fs::read_to_string(&log_path).unwrap_or_default();
    let tail: Vec<&str> = said.lines().rev().take(20).collect();
    assert!(
        status.success(),
        "{page} line {line}: `{command}` failed ({status}) in a fresh clone; fix the example or \
         mark its block <!-- readme-test: skip (why) -->:\n{}",
        tail.into_iter().rev().collect::<Vec<_>>().join("\n")
    );
    assert!(
        !said.contains("UNTRAINED"),
        "{page} line {line}: `{command}` kept an untrained network; give it more --epochs:\n{said}"
    );
}

#[test]
fn the_readme_examples_run_in_order_in_a_fresh_clone() {
    let Some(reference) = support::authors_data() else { return };
    let root = tempfile::tempdir().unwrap();
    let (clone, bin) = fresh_clone(root.path(), &reference);
    let mut ran = 0;
    for page in PAGES {
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(page))
            .unwrap_or_else(|e| panic!("{page}: {e}"));
        for block in blocks(page, &text) {
            ran += run_block(&clone, &bin, page, block);
        }
    }
    assert!(ran > 10, "only {ran} example commands ran");
}

/// Runs one block of `page` in the clone (a file block is written), and says how many
/// commands it ran.
fn run_block(clone: &Path, bin: &Path, page: &str, block: Block) -> usize {
    match block {
        Block::File { name, text } => {
            let path = clone.join(&name);
            std::fs::write(&path, &text).unwrap();
            if name.starts_with("study") {
                empathic::study::protocol::Protocol::read(&path)
                    .unwrap_or_else(|e| panic!("{page}'s {name} as written: {e}"));
                let placeholder = text
                    .lines()
                    .find(|line| !line.trim_start().starts_with('#') && line.contains("\"...\""));
                assert_eq!(placeholder, None, "{page}'s {name} sets a literal \"...\"");
            }
            0
        }
        Block::Shell { directive: Directive::Skip, .. } => 0,
        Block::Shell { directive, commands } => {
            for (line, command) in &commands {
                let command = match &directive {
                    Directive::Append(args) => format!("{command} {args}"),
                    _ => command.clone(),
                };
                run(clone, bin, page, *line, &command);
            }
            commands.len()
        }
    }
}

#[test]
fn every_page_of_docs_is_run_with_the_examples() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let mut pages: Vec<String> = std::fs::read_dir(docs)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e.eq_ignore_ascii_case("md")))
        .map(|path| format!("docs/{}", path.file_name().unwrap().to_string_lossy()))
        .collect();
    pages.sort();
    let mut listed: Vec<String> =
        PAGES.iter().filter(|p| p.starts_with("docs/")).map(|p| (*p).to_owned()).collect();
    listed.sort();
    assert_eq!(pages, listed, "a page of docs/ missing from PAGES (or listed but gone)");
}

#[test]
fn the_readme_is_short_lists_its_sections_and_states_the_sizes_the_views_need() {
    use empathic::app::view_id::ViewId;
    use empathic::ui::shell::min_size;

    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 400, "the README is {lines} lines; the reference belongs in docs/");
    for heading in readme.lines().filter_map(|l| l.strip_prefix("## ")) {
        if heading == "Contents" {
            continue;
        }
        let anchor = heading.to_lowercase().replace(' ', "-");
        let entry = format!("- [{heading}](#{anchor})");
        assert!(readme.contains(&entry), "the contents list lacks {entry}");
    }
    let largest = |views: &[ViewId]| {
        views.iter().map(|&v| min_size(v)).fold((0, 0), |(w, h), (vw, vh)| (w.max(vw), h.max(vh)))
    };
    let said = |(width, height): (u16, u16), what: &str| {
        let size = format!("{width}x{height}");
        assert!(readme.contains(&size), "the README should say {what} needs {size}");
    };
    said(largest(&ViewId::ALL), "the application");
    said(largest(&[ViewId::Sorting, ViewId::Train, ViewId::Evaluate]), "Sorting, Train, Evaluate");
    said(min_size(ViewId::Practice), "Practice (and record)");
}

#[test]
fn markers_and_commands_are_read_as_documented() {
    let readme = format!(
        "```sh\nnot-run\n```\n{START}\n<!-- readme-test: skip (a terminal view) -->\n```sh\n\
         cargo run --release -- record --out x/\n```\n\
         <!-- readme-test: append --epochs 1 (minutes) -->\n\n```sh\n# a comment\n\
         cargo run --release -- train --sessions s \\\n    --out r   # trailing\n\
         empathic features webcam.csv > f.csv\n```\n```toml\n# study.toml: a study\nname = \"x\"\n```\n"
    );
    let blocks = blocks("README.md", &readme);
    assert_eq!(blocks.len(), 3);
    assert!(matches!(&blocks[0], Block::Shell { directive: Directive::Skip, .. }));
    let Block::Shell { directive, commands } = &blocks[1] else { panic!("{blocks:?}") };
    assert_eq!(directive, &Directive::Append("--epochs 1".to_owned()));
    assert_eq!(
        commands,
        &[
            (13, "empathic train --sessions s --out r".to_owned()),
            (15, "empathic features webcam.csv > f.csv".to_owned())
        ]
    );
    assert!(matches!(&blocks[2], Block::File { name, .. } if name == "study.toml"));
}

#[test]
#[should_panic(expected = "is not an empathic command")]
fn an_unmarked_block_of_other_commands_fails() {
    blocks("README.md", &format!("{START}\n```sh\ncargo bench\n```\n"));
}

#[test]
#[should_panic(expected = "needs a (reason)")]
fn a_marker_without_a_reason_fails() {
    blocks("README.md", &format!("{START}\n<!-- readme-test: skip -->\n```sh\nempathic x\n```\n"));
}
