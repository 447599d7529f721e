//! The OpenFace file variants met in practice, each built from a small inline example and
//! run through the reader and the feature pipeline, plus a fuzz-style test over mutated
//! inputs: no byte sequence may make the reader or the pipeline panic.

use crate::support;

use empathic::reactions::features::{PooledFrame, Stride, extract};
use empathic::reactions::live::{LiveEvent, LiveSource};
use empathic::reactions::openface::{AU_C, AU_R, POSE, parse_csv};
use empathic::reactions::windows::event_frame;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How a tool wrote the file.
#[derive(Clone, Copy)]
struct Style {
    header_sep: &'static str,
    row_sep: &'static str,
    newline: &'static str,
    face_id: bool,
    /// Extra columns OpenFace writes that the pipeline ignores (gaze, landmarks).
    extra: bool,
    /// AU presences before intensities and pose last (a rewritten file).
    reordered: bool,
    fps: f64,
}

const OPENFACE: Style = Style {
    header_sep: ", ",
    row_sep: ", ",
    newline: "\n",
    face_id: true,
    extra: true,
    reordered: false,
    fps: 30.0,
};

/// A nodding, smiling face for `rows` frames; rows in `lost` are untracked with absurd
/// pose values.
fn csv(style: Style, rows: usize, lost: &[usize]) -> String {
    let mut names: Vec<String> = vec!["frame".into()];
    if style.face_id {
        names.push("face_id".into());
    }
    names.extend(["timestamp", "confidence", "success"].map(String::from));
    if style.extra {
        names.extend(["gaze_0_x", "gaze_0_y", "x_0", "y_0"].map(String::from));
    }
    let groups: [Vec<String>; 3] = [
        POSE.map(String::from).into(),
        AU_R.map(String::from).into(),
        AU_C.map(String::from).into(),
    ];
    let order: [usize; 3] = if style.reordered { [2, 1, 0] } else { [0, 1, 2] };
    for g in order {
        names.extend(groups[g].iter().cloned());
    }
    let mut out = names.join(style.header_sep) + style.newline;
    for i in 0..rows {
        let t = i as f64 / style.fps;
        let tracked = !lost.contains(&i);
        let mut fields = vec![(i + 1).to_string()];
        if style.face_id {
            fields.push("0".into());
        }
        fields.push(format!("{t:.3}"));
        fields.push(if tracked { "0.97" } else { "0.03" }.into());
        fields.push(if tracked { "1" } else { "0" }.into());
        if style.extra {
            fields.extend(["0.12", "-0.30", "512.3", "388.1"].map(String::from));
        }
        let nod = 0.1 * (std::f64::consts::TAU * 2.5 * t).sin();
        let pose: Vec<String> = if tracked {
            vec![
                "12.5".into(),
                "-8.1".into(),
                "610.0".into(),
                format!("{nod:.3}"),
                "0.020".into(),
                "-0.010".into(),
            ]
        } else {
            ["-2371.9", "8841.0", "-1.0e5", "3.140", "-3.141", "2.718"].map(String::from).into()
        };
        let smile = if (20..50).contains(&i) { 2.4 } else { 0.3 };
        let au_r: Vec<String> = (0..17)
            .map(|k| format!("{:.2}", if k == 8 { smile } else { 0.1 * f64::from(k) }))
            .collect();
        let au_c: Vec<String> = (0..18)
            .map(|k| if (k == 8 && smile > 1.0) || k == 17 { "1.00" } else { "0.00" }.to_owned())
            .collect();
        let groups = [pose, au_r, au_c];
        for g in order {
            fields.extend(groups[g].iter().cloned());
        }
        out.push_str(&fields.join(style.row_sep));
        out.push_str(style.newline);
    }
    out
}

fn pooled(text: &str) -> Vec<PooledFrame> {
    let recording = parse_csv(text.as_bytes(), "variant.csv").expect("variant parses");
    assert_eq!(recording.torn_final_line, None);
    extract(&recording.frames, Stride::DEFAULT)
}

#[test]
fn separator_styles_give_the_same_features() {
    let reference = pooled(&csv(OPENFACE, 120, &[]));
    assert_eq!(reference.len(), 24);
    for (header_sep, row_sep) in [(", ", ","), (", ", ",  "), (",", ","), (",", ", ")] {
        let style = Style { header_sep, row_sep, ..OPENFACE };
        assert_eq!(pooled(&csv(style, 120, &[])), reference, "{header_sep:?} / {row_sep:?}");
    }
}

#[test]
fn crlf_line_endings_give_the_same_features() {
    let style = Style { newline: "\r\n", ..OPENFACE };
    assert_eq!(pooled(&csv(style, 120, &[])), pooled(&csv(OPENFACE, 120, &[])));
}

#[test]
fn files_without_face_id_give_the_same_features() {
    let style = Style { face_id: false, ..OPENFACE };
    assert_eq!(pooled(&csv(style, 120, &[])), pooled(&csv(OPENFACE, 120, &[])));
}

#[test]
fn trimmed_and_reordered_column_groups_give_the_same_features() {
    let reference = pooled(&csv(OPENFACE, 120, &[]));
    let trimmed = Style { extra: false, ..OPENFACE };
    assert_eq!(pooled(&csv(trimmed, 120, &[])), reference, "-aus -pose run");
    let reordered = Style { extra: false, reordered: true, ..OPENFACE };
    assert_eq!(pooled(&csv(reordered, 120, &[])), reference, "rewritten column order");
}

#[test]
fn a_final_row_cut_off_mid_line_is_dropped_with_a_warning() {
    let full = csv(OPENFACE, 30, &[]);
    let cut = &full[..full.len() - 40];
    let recording = parse_csv(cut.as_bytes(), "cam.csv").expect("torn file still reads");
    assert_eq!(recording.frames.len(), 29);
    let torn = recording.torn_final_line.expect("the torn line is reported");
    assert_eq!((torn.line, torn.rows_kept), (31, 29));
    assert_eq!(
        extract(&recording.frames, Stride::DEFAULT),
        pooled(&full.lines().take(30).fold(String::new(), |text, l| text + l + "\n"))
    );
}

#[test]
fn untracked_runs_with_absurd_poses_do_not_reach_the_features() {
    let lost: Vec<usize> = (60..75).collect();
    let with_garbage = pooled(&csv(OPENFACE, 120, &lost));
    // The same file with sane numbers in the untracked rows gives the same features:
    // untracked rows only repeat the newest tracked vector.
    let sane = csv(OPENFACE, 120, &lost)
        .replace("-2371.9, 8841.0, -1.0e5, 3.140, -3.141, 2.718", "0.0, 0.0, 0.0, 0.0, 0.0, 0.0");
    assert_eq!(with_garbage, pooled(&sane));
    // During the run the pooled frames freeze at the last tracked vector.
    let during: Vec<&PooledFrame> =
        with_garbage.iter().filter(|p| (66..=75).contains(&p.frame)).collect();
    assert_eq!(during.len(), 2);
    assert_eq!(
        during[0].values.map(f64::to_bits),
        during[1].values.map(f64::to_bits),
        "frozen during the run"
    );
    assert!(with_garbage.iter().all(|p| p.values.iter().all(|v| v.abs() < 10.0)));
}

#[test]
fn time_comes_from_timestamps_at_25_and_30_fps() {
    for fps in [25.0, 30.0] {
        let frames = pooled(&csv(Style { fps, ..OPENFACE }, 150, &[]));
        let index = event_frame(&frames, 2.0).expect("2 s is inside the recording");
        let step = 5.0 / fps;
        assert!(
            frames[index].timestamp >= 2.0 && frames[index].timestamp < 2.0 + step + 1e-9,
            "{fps} fps"
        );
    }
}

#[test]
fn a_missing_column_names_it_and_the_file() {
    let text = csv(OPENFACE, 3, &[]).replacen(", AU45_c", "", 1);
    let error = parse_csv(text.as_bytes(), "trimmed.csv").unwrap_err().to_string();
    assert!(error.starts_with("trimmed.csv: missing column `AU45_c`"), "{error}");
}

/// Mutates a valid file the ways real files break and random bytes do.
fn mutate(rng: &mut ChaCha8Rng, base: &[u8]) -> Vec<u8> {
    let mut bytes = base.to_vec();
    for _ in 0..rng.random_range(1..6) {
        if bytes.is_empty() {
            bytes.push(rng.random());
            continue;
        }
        let at = rng.random_range(0..bytes.len());
        match rng.random_range(0..8) {
            0 => bytes[at] = rng.random(),
            1 => bytes.insert(at, *b",\n\r \"-.e0".get(rng.random_range(0..10)).unwrap_or(&b',')),
            2 => {
                bytes.remove(at);
            }
            3 => bytes.truncate(at),
            4 => {
                let end = (at + rng.random_range(1..40)).min(bytes.len());
                let chunk = bytes[at..end].to_vec();
                let to = rng.random_range(0..bytes.len());
                bytes.splice(to..to, chunk);
            }
            5 => bytes.splice(at..at, b"nan".iter().copied()).for_each(drop),
            6 => bytes.splice(at..at, b"1e308".iter().copied()).for_each(drop),
            _ => bytes.splice(at..at, [0xff, 0xfe, 0x00]).for_each(drop),
        }
    }
    bytes
}

#[test]
fn mutated_inputs_never_panic() {
    let Some(reference) = support::authors_data() else { return };
    let small = csv(OPENFACE, 12, &[3, 4]).into_bytes();
    let real = std::fs::read(reference.join("openface/facsvatar_demo.csv")).expect("fixture reads");
    let real: Vec<u8> = real
        .split(|&b| b == b'\n')
        .take(8)
        .flat_map(|l| l.iter().copied().chain([b'\n']))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut ok, mut errors) = (0, 0);
    for case in 0..3000 {
        let base = if case % 4 == 0 { &real } else { &small };
        let input = mutate(&mut rng, base);
        match parse_csv(&input, "fuzz.csv") {
            Ok(recording) => {
                ok += 1;
                for stride in [1, 5] {
                    extract(&recording.frames, Stride::new(stride).unwrap());
                }
            }
            Err(error) => {
                errors += 1;
                assert!(error.to_string().starts_with("fuzz.csv"), "{error}");
            }
        }
    }
    assert!(
        ok > 100 && errors > 100,
        "mutations should both pass and fail: {ok} ok, {errors} errors"
    );
}

#[test]
fn mutated_live_streams_never_panic() {
    let small = csv(OPENFACE, 12, &[3]).into_bytes();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..60 {
        let input = mutate(&mut rng, &small);
        let mut source = LiveSource::from_reader(std::io::Cursor::new(input), "fuzz");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
        loop {
            let events = source.poll();
            if events.iter().any(|e| matches!(e, LiveEvent::Ended { .. } | LiveEvent::Failed(_)))
                || source.is_finished()
            {
                break;
            }
            assert!(std::time::Instant::now() < deadline, "the reader neither ended nor failed");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
}
