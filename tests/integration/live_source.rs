//! Live sources: following a CSV another thread is still writing, standard-input-like
//! streams, the real-time simulated observer, and the statistics shown for them.

use std::io::Write;
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use empathic::reactions::live::{LiveEvent, LiveSource, LiveStats};
use empathic::reactions::observer::{Difficulty, Population};
use empathic::reactions::openface::{CsvWriter, Frame};

fn frame(number: u64, success: bool) -> Frame {
    Frame {
        frame: number,
        face_id: 0,
        timestamp: number as f64 / 30.0,
        confidence: 0.95,
        success,
        au_c: [0.0; 18],
        au_r: [0.5; 17],
        pose: [1.0, 2.0, 600.0, 0.1, 0.0, 0.0],
    }
}

fn header() -> String {
    let mut text = String::new();
    CsvWriter.write_header(&mut text);
    text
}

fn row(number: u64) -> String {
    let mut text = String::new();
    CsvWriter.write_row(&mut text, &frame(number, true));
    text
}

/// Polls until `done` holds for the events so far, or fails after a generous timeout.
fn collect_until(source: &mut LiveSource, done: impl Fn(&[LiveEvent]) -> bool) -> Vec<LiveEvent> {
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut events = Vec::new();
    while !done(&events) {
        assert!(Instant::now() < deadline, "timed out; got {events:?}");
        events.extend(source.poll());
        std::thread::sleep(Duration::from_millis(5));
    }
    events
}

fn frame_numbers(events: &[LiveEvent]) -> Vec<u64> {
    events
        .iter()
        .filter_map(|e| match e {
            LiveEvent::Frame { frame, .. } => Some(frame.frame),
            _ => None,
        })
        .collect()
}

#[test]
fn follows_a_file_appended_by_another_thread_and_holds_back_torn_lines() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("webcam.csv");
    let mut source = LiveSource::follow_every(&path, Duration::from_millis(2));
    // The file does not exist yet: OpenFace has not started.
    let events = collect_until(&mut source, |e| !e.is_empty());
    assert!(matches!(events.as_slice(), [LiveEvent::Missing { .. }]), "{events:?}");

    let (step_tx, step_rx) = channel::<()>();
    let writer_path = path.clone();
    let writer = std::thread::spawn(move || {
        let mut file = std::fs::File::create(&writer_path).unwrap();
        file.write_all(header().as_bytes()).unwrap();
        for n in 1..=5 {
            file.write_all(row(n).as_bytes()).unwrap();
            file.flush().unwrap();
        }
        let sixth = row(6);
        let (first, second) = sixth.split_at(sixth.len() / 2);
        file.write_all(first.as_bytes()).unwrap();
        file.flush().unwrap();
        step_rx.recv().unwrap();
        file.write_all(second.as_bytes()).unwrap();
        file.write_all(b"not, a, row\n").unwrap();
        file.write_all(row(7).as_bytes()).unwrap();
        file.flush().unwrap();
    });

    let events = collect_until(&mut source, |e| frame_numbers(e).len() == 5);
    assert!(matches!(events[0], LiveEvent::Header { .. }));
    // Half of row 6 has been written: nothing of it may come out yet.
    std::thread::sleep(Duration::from_millis(30));
    let held = source.poll();
    assert!(held.is_empty(), "partial line leaked: {held:?}");
    step_tx.send(()).unwrap();
    let events = collect_until(&mut source, |e| frame_numbers(e).len() == 2);
    writer.join().unwrap();
    assert_eq!(frame_numbers(&events), [6, 7]);
    let bad: Vec<String> = events
        .iter()
        .filter_map(|e| match e {
            LiveEvent::BadLine { error, .. } => Some(error.to_string()),
            _ => None,
        })
        .collect();
    assert_eq!(bad.len(), 1);
    assert!(bad[0].contains("webcam.csv:8: column `frame`: `not` is not a number"), "{bad:?}");
    match &events[0] {
        LiveEvent::Frame { line, line_number, .. } => {
            assert_eq!(line, row(6).trim_end());
            assert_eq!(*line_number, 7);
        }
        other => panic!("expected row 6, got {other:?}"),
    }
}

#[test]
fn a_stream_that_ends_mid_line_reports_the_torn_line() {
    let mut text = header();
    text.push_str(&row(1));
    text.push_str(&row(2));
    let third = row(3);
    text.push_str(&third[..third.len() - 30]);
    let mut source = LiveSource::from_reader(std::io::Cursor::new(text.into_bytes()), "<stdin>");
    let events =
        collect_until(&mut source, |e| e.iter().any(|e| matches!(e, LiveEvent::Ended { .. })));
    assert_eq!(frame_numbers(&events), [1, 2]);
    let Some(LiveEvent::Ended { torn: Some(torn) }) = events.last() else {
        panic!("expected a torn line, got {events:?}");
    };
    assert_eq!((torn.line, torn.rows_kept), (4, 2));
    assert!(torn.to_string().starts_with("<stdin>:4: final line cut off"));
    let deadline = Instant::now() + Duration::from_secs(20);
    while !source.is_finished() {
        assert!(Instant::now() < deadline, "the reader thread did not stop");
        assert!(source.poll().is_empty());
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_complete_last_row_without_line_ending_is_kept() {
    let mut text = header();
    text.push_str(row(1).trim_end());
    let mut source = LiveSource::from_reader(std::io::Cursor::new(text.into_bytes()), "<stdin>");
    let events =
        collect_until(&mut source, |e| e.iter().any(|e| matches!(e, LiveEvent::Ended { .. })));
    assert_eq!(frame_numbers(&events), [1]);
    assert!(matches!(events.last(), Some(LiveEvent::Ended { torn: None })));
}

#[test]
fn a_header_without_needed_columns_fails_the_source() {
    let text = "frame, timestamp, confidence, success\n1, 0.0, 0.9, 1\n";
    let mut source = LiveSource::from_reader(std::io::Cursor::new(text.as_bytes().to_vec()), "cam");
    let events = collect_until(&mut source, |e| !e.is_empty());
    match &events[0] {
        LiveEvent::Failed(error) => {
            assert!(error.to_string().starts_with("cam: missing column `AU01_c`"));
        }
        other => panic!("expected a failure, got {other:?}"),
    }
}

#[test]
fn the_simulated_observer_goes_through_the_same_parser() {
    let person = Population::new(1, Difficulty::Easy).person(0);
    let (_events, receiver) = channel();
    let mut source = LiveSource::simulated(&person, 0, receiver, Some(Duration::from_millis(200)));
    let events =
        collect_until(&mut source, |e| e.iter().any(|e| matches!(e, LiveEvent::Ended { .. })));
    assert!(matches!(events[0], LiveEvent::Header { .. }));
    let numbers = frame_numbers(&events);
    assert_eq!(numbers, (1..=7).collect::<Vec<u64>>(), "frames at 0, 1/30, ... 0.2 s");
}

#[test]
fn stats_report_rate_staleness_and_tracking() {
    let start = Instant::now();
    let mut stats = LiveStats::default();
    assert_eq!(stats.since_last_frame(start), None);
    assert_eq!(stats.success_rate(start), None);
    for i in 0..60_u32 {
        let arrived = start + Duration::from_millis(u64::from(i) * 50);
        stats.record(&LiveEvent::Frame {
            line: String::new(),
            line_number: i as usize + 2,
            frame: frame(u64::from(i), i % 4 != 0),
            arrived,
        });
    }
    let now = start + Duration::from_millis(59 * 50 + 500);
    assert_eq!(stats.frames(), 60);
    assert_eq!(stats.since_last_frame(now), Some(Duration::from_millis(500)));
    // The last 2 s hold frames 30..=59 arriving 1.45-2.95 s.
    let in_window = (0..60).filter(|i| 2950 + 500 - i * 50 <= 2000).count();
    assert!((stats.fps(now) - in_window as f64 / 2.0).abs() < 1e-9);
    let rate = stats.success_rate(now).unwrap();
    assert!((rate - 0.75).abs() < 0.05, "{rate}");
}

#[test]
fn a_rewritten_file_is_read_again_from_its_start() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("webcam.csv");
    std::fs::write(&path, header() + &row(1) + &row(2) + &row(3)).unwrap();
    let mut source = LiveSource::follow_every(&path, Duration::from_millis(2));
    let events = collect_until(&mut source, |e| frame_numbers(e).len() == 3);
    assert_eq!(frame_numbers(&events), [1, 2, 3]);
    // A new OpenFace run replaces the file with a shorter one.
    let replacement = dir.path().join("new.csv");
    std::fs::write(&replacement, header() + &row(1)).unwrap();
    std::fs::rename(&replacement, &path).unwrap();
    let events = collect_until(&mut source, |e| frame_numbers(e).len() == 1);
    assert!(matches!(events[0], LiveEvent::Restarted { .. }), "{events:?}");
    assert!(matches!(events[1], LiveEvent::Header { .. }), "{events:?}");
    match &events[2] {
        LiveEvent::Frame { line_number, .. } => assert_eq!(*line_number, 2),
        other => panic!("expected the new run's first row, got {other:?}"),
    }
}

#[test]
fn a_followed_file_is_said_missing_until_it_appears() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("webcam.csv");
    let mut source = LiveSource::follow_every(&path, Duration::from_millis(2));
    let events = collect_until(&mut source, |e| !e.is_empty());
    assert!(matches!(&events[0], LiveEvent::Missing { path: p } if *p == path), "{events:?}");
    std::thread::sleep(Duration::from_millis(20));
    assert!(source.poll().is_empty(), "said once");
    std::fs::write(&path, [header(), row(1)].concat()).unwrap();
    let events = collect_until(&mut source, |e| frame_numbers(e) == [1]);
    assert!(matches!(events[0], LiveEvent::Header { .. }), "{events:?}");
}

#[test]
fn crlf_lines_are_passed_on_as_received() {
    let text = [header(), row(1), row(2)].concat().replace('\n', "\r\n");
    let mut source = LiveSource::from_reader(std::io::Cursor::new(text.clone()), "<stdin>");
    let events =
        collect_until(&mut source, |e| e.iter().any(|e| matches!(e, LiveEvent::Ended { .. })));
    assert_eq!(frame_numbers(&events), [1, 2]);
    let received: String = events
        .iter()
        .filter_map(|e| match e {
            LiveEvent::Header { line, .. } | LiveEvent::Frame { line, .. } => {
                Some(format!("{line}\n"))
            }
            _ => None,
        })
        .collect();
    assert_eq!(received, text, "the recorder appends each line and a \\n, as the file had");
}
