//! The legacy `.record` format of the reference environment (study and pilot variants).
//!
//! ```text
//! max_step_limit:200
//! <blank, optional>
//! 8 lines of 8 digits      the field after the step (first block: the initial field)
//! R=<int>                  reward of that step
//! end=<True|False>
//! punch:<True|False>       the wall rule fired
//! pwall_pos:<[x, y] or Point(x=.., y=..)>
//! direction:(dx,dy)        heading after the step
//! Agent:<0|1|2>            active pseudo-optimal policy (absent in pilot files)
//! <blank>
//! ...
//! {python dict of episode statistics}
//! ```

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use super::dynamics::{EpisodeConfig, RewardConfig};
use super::field::{Field, FieldError, Heading, ObjectKind, Point, SIDE};

/// One block of a recording: the field after a step and what the step did.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedStep {
    pub field: Field,
    pub reward: i32,
    pub end: bool,
    /// Whether the wall rule fired on this step.
    pub punch: bool,
    /// The last wall cell punched so far (`[0, 0]` before any).
    pub last_punched: Option<Point>,
    /// The `direction:` line: the heading after the step.
    pub heading: Heading,
    /// The `Agent:` line: the active pseudo-optimal policy, absent in pilot files.
    pub policy: Option<u8>,
    /// The 1-based line where this block's field starts.
    pub line: usize,
}

/// The reward table of a recording, as read from its steps.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RewardsRead {
    pub rewards: RewardConfig,
    /// Per type ([`ObjectKind::index`]), the first line paying the amount used, or none
    /// when the bus never entered one (the study's value is used).
    pub read_at: [Option<usize>; 3],
    pub conflicts: Vec<RewardConflict>,
}

/// An object type the file pays two different amounts for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RewardConflict {
    pub kind: ObjectKind,
    /// The type's usual amount and the first line paying it, then another amount and
    /// the first line paying that.
    pub first: (i32, usize),
    pub second: (i32, usize),
}

/// A value of the episode-statistics dictionary.
#[derive(Debug, Clone, PartialEq)]
pub enum StatValue {
    Int(i64),
    Float(f64),
    Text(String),
}

/// A whole recorded episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub step_limit: u32,
    /// The initial field first, then one block per step.
    pub steps: Vec<RecordedStep>,
    /// The closing dictionary, in file order; empty when the file has none.
    pub statistics: Vec<(String, StatValue)>,
    /// The 1-based line of the statistics dictionary, when present.
    pub statistics_line: Option<usize>,
}

/// A `.record` file that cannot be read; names the file and line.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", location(.path, *.line))]
pub struct RecordError {
    pub path: PathBuf,
    pub line: usize,
    pub kind: RecordErrorKind,
}

#[derive(Debug, thiserror::Error)]
pub enum RecordErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[from] io::Error),
    #[error("expected `max_step_limit:<steps>` as the first line, found {0:?}")]
    MissingStepLimit(String),
    #[error("truncated block: {0}")]
    Truncated(String),
    #[error("field row {row} is {text:?}; a row is 8 digits")]
    BadRow { row: usize, text: String },
    #[error("field row {row}, column {column}: {found:?} is not a cell code 0 to 6")]
    BadDigit { row: usize, column: usize, found: char },
    #[error("bad field: {0}")]
    Field(#[from] FieldError),
    #[error(
        "unknown key in line {0:?}; expected R=, end=, punch:, pwall_pos:, direction: or Agent:"
    )]
    UnknownKey(String),
    #[error("`{key}` appears twice in one block")]
    DuplicateKey { key: &'static str },
    #[error("bad value for `{key}`: {text:?} (expected {expected})")]
    BadValue { key: &'static str, text: String, expected: &'static str },
    #[error("the block starting at line {block_line} has no `{key}` line")]
    MissingKey { key: &'static str, block_line: usize },
    #[error("the file has {found} steps but max_step_limit is {limit}")]
    TooManySteps { found: usize, limit: u32 },
    #[error("the file has no field block")]
    Empty,
    #[error("bad statistics entry {0:?}; expected 'name': value")]
    BadStatistic(String),
    #[error("unexpected text after the statistics: {0:?}")]
    TrailingText(String),
}

/// `file:line`, or the file alone for errors about the whole file (line 0).
fn location(path: &Path, line: usize) -> String {
    if line == 0 { path.display().to_string() } else { format!("{}:{line}", path.display()) }
}

/// The start of a line quoted in an error, so a wrong file does not flood the terminal.
fn excerpt(text: &str) -> String {
    const LONGEST: usize = 60;
    match text.char_indices().nth(LONGEST) {
        Some((end, _)) => format!("{}...", &text[..end]),
        None => text.to_owned(),
    }
}

impl Recording {
    /// Reads a `.record` file.
    pub fn read(path: &Path) -> Result<Self, RecordError> {
        let text = std::fs::read_to_string(path).map_err(|e| RecordError {
            path: path.to_owned(),
            line: 0,
            kind: e.into(),
        })?;
        Self::parse(&text).map_err(|(line, kind)| RecordError { path: path.to_owned(), line, kind })
    }

    /// Parses the text of a `.record` file; errors carry the 1-based line.
    pub fn parse(text: &str) -> Result<Self, (usize, RecordErrorKind)> {
        Parser::new(text).recording()
    }

    /// Steps taken (blocks after the initial field).
    pub fn step_count(&self) -> usize {
        self.steps.len().saturating_sub(1)
    }

    /// The settings this file was recorded with: its step limit and the reward table it
    /// records ([`Self::rewards_read`]).
    pub fn episode_config(&self) -> EpisodeConfig {
        EpisodeConfig { steps: self.step_limit, rewards: self.rewards_read().rewards }
    }

    /// The reward table the file records: what the steps that enter each object type
    /// pay (the step limit does not tell: 400-step files pay +6 or +2 per passenger). A
    /// type the bus never entered keeps the study's value; a type paid different amounts
    /// takes its most frequent one, and each other amount is a conflict.
    pub fn rewards_read(&self) -> RewardsRead {
        // Per type: each amount paid, with how often and the first line paying it.
        let mut paid: [Vec<(i32, usize, usize)>; 3] = Default::default();
        for pair in self.steps.windows(2) {
            let (before, after) = (&pair[0], &pair[1]);
            let Some(kind) = before.field.object_at(after.field.bus().head) else {
                continue;
            };
            let amounts = &mut paid[kind.index()];
            match amounts.iter_mut().find(|(amount, _, _)| *amount == after.reward) {
                Some((_, count, _)) => *count += 1,
                None => amounts.push((after.reward, 1, after.line)),
            }
        }
        let usual = |amounts: &[(i32, usize, usize)]| {
            amounts.iter().copied().reduce(|best, next| if next.1 > best.1 { next } else { best })
        };
        let mut conflicts = Vec::new();
        for kind in ObjectKind::ALL {
            let amounts = &paid[kind.index()];
            if let Some((amount, _, line)) = usual(amounts) {
                conflicts.extend(amounts.iter().filter(|a| a.0 != amount).map(|other| {
                    RewardConflict { kind, first: (amount, line), second: (other.0, other.2) }
                }));
            }
        }
        let value = |kind: ObjectKind| {
            usual(&paid[kind.index()]).map_or(RewardConfig::STUDY.reward(kind), |a| a.0)
        };
        RewardsRead {
            rewards: RewardConfig {
                passenger: value(ObjectKind::Passenger),
                roadblock: value(ObjectKind::Roadblock),
                parked_car: value(ObjectKind::ParkedCar),
            },
            read_at: ObjectKind::ALL.map(|kind| usual(&paid[kind.index()]).map(|a| a.2)),
            conflicts,
        }
    }

    /// An integer entry of the statistics dictionary.
    pub fn statistic(&self, name: &str) -> Option<i64> {
        self.statistics.iter().find_map(|(key, value)| match value {
            StatValue::Int(v) if key == name => Some(*v),
            _ => None,
        })
    }

    /// Writes the recording in the legacy format.
    pub fn to_legacy_text(&self) -> String {
        let mut out = format!("max_step_limit:{}\n\n", self.step_limit);
        for step in &self.steps {
            write_step(&mut out, step);
        }
        write_statistics(&mut out, &self.statistics);
        out
    }
}

fn write_step(out: &mut String, step: &RecordedStep) {
    for row in step.field.grid() {
        for code in row {
            out.push(char::from(b'0' + code));
        }
        out.push('\n');
    }
    let python_bool = |b: bool| if b { "True" } else { "False" };
    let wall = step
        .last_punched
        .map_or_else(|| "[0, 0]".to_owned(), |p| format!("Point(x={}, y={})", p.x, p.y));
    let (dx, dy) = step.heading.delta();
    let _ = write!(
        out,
        "R={}\nend={}\npunch:{}\npwall_pos:{wall}\ndirection:({dx},{dy})\n",
        step.reward,
        python_bool(step.end),
        python_bool(step.punch),
    );
    if let Some(policy) = step.policy {
        let _ = writeln!(out, "Agent:{policy}");
    }
    out.push('\n');
}

/// Writes the dictionary as Python's `pprint` does: sorted keys, one per line.
fn write_statistics(out: &mut String, statistics: &[(String, StatValue)]) {
    let mut entries: Vec<_> = statistics.iter().collect();
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    for (i, (key, value)) in entries.iter().enumerate() {
        let open = if i == 0 { "{" } else { " " };
        let close = if i + 1 == entries.len() { "}\n" } else { ",\n" };
        let _ = write!(out, "{open}'{key}': {}{close}", python_repr(value));
    }
}

fn python_repr(value: &StatValue) -> String {
    match value {
        StatValue::Int(v) => v.to_string(),
        StatValue::Float(v) if v.fract() == 0.0 && v.is_finite() => format!("{v:.1}"),
        StatValue::Float(v) => format!("{v}"),
        StatValue::Text(s) => format!("'{s}'"),
    }
}

type ParseResult<T> = Result<T, (usize, RecordErrorKind)>;

struct Parser<'a> {
    lines: std::iter::Peekable<std::iter::Enumerate<std::str::Lines<'a>>>,
    last_line: usize,
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        Self { lines: text.lines().enumerate().peekable(), last_line: 0 }
    }

    fn next_line(&mut self) -> Option<(usize, &'a str)> {
        let (index, line) = self.lines.next()?;
        self.last_line = index + 1;
        Some((index + 1, line.trim_end_matches('\r')))
    }

    fn peek_line(&mut self) -> Option<&'a str> {
        self.lines.peek().map(|(_, line)| line.trim_end_matches('\r'))
    }

    fn skip_blank(&mut self) {
        while self.peek_line().is_some_and(|l| l.trim().is_empty()) {
            self.next_line();
        }
    }

    fn recording(mut self) -> ParseResult<Recording> {
        let step_limit = self.step_limit()?;
        let mut steps = Vec::new();
        let mut statistics = Vec::new();
        let mut statistics_line = None;
        loop {
            self.skip_blank();
            match self.peek_line() {
                None => break,
                Some(line) if line.starts_with('{') => {
                    statistics_line = Some(self.last_line + 1);
                    statistics = self.statistics()?;
                    self.skip_blank();
                    if let Some((line_no, text)) = self.next_line() {
                        return Err((line_no, RecordErrorKind::TrailingText(excerpt(text))));
                    }
                    break;
                }
                Some(_) => steps.push(self.block()?),
            }
        }
        if steps.is_empty() {
            return Err((self.last_line.max(1), RecordErrorKind::Empty));
        }
        if steps.len() > step_limit as usize + 1 {
            let line = steps.last().map_or(0, |s: &RecordedStep| s.line);
            let found = steps.len() - 1;
            return Err((line, RecordErrorKind::TooManySteps { found, limit: step_limit }));
        }
        Ok(Recording { step_limit, steps, statistics, statistics_line })
    }

    fn step_limit(&mut self) -> ParseResult<u32> {
        self.skip_blank();
        let (line_no, line) = self.next_line().ok_or((1, RecordErrorKind::Empty))?;
        line.strip_prefix("max_step_limit:")
            .and_then(|v| v.trim().parse().ok())
            .ok_or_else(|| (line_no, RecordErrorKind::MissingStepLimit(excerpt(line))))
    }

    fn block(&mut self) -> ParseResult<RecordedStep> {
        let block_line = self.last_line + 1;
        let field = self.field()?;
        let mut keys = BlockKeys::default();
        while self.peek_line().is_some_and(|line| {
            !line.trim().is_empty() && !line.starts_with('{') && !is_grid_row(line)
        }) {
            let Some((line_no, line)) = self.next_line() else {
                break;
            };
            keys.read(line).map_err(|kind| (line_no, kind))?;
        }
        keys.finish(field, block_line)
    }

    fn field(&mut self) -> ParseResult<Field> {
        let mut grid = [[0u8; SIDE as usize]; SIDE as usize];
        let mut first_line = self.last_line + 1;
        for (row, cells) in grid.iter_mut().enumerate() {
            let Some((line_no, line)) = self.next_line() else {
                let found = format!("expected 8 field rows, the file ends after {row}");
                return Err((self.last_line, RecordErrorKind::Truncated(found)));
            };
            if row == 0 {
                first_line = line_no;
            }
            if line.len() != SIDE as usize || !line.is_ascii() {
                let kind =
                    if row > 0 && !is_grid_row(line) && !line.chars().any(|c| c.is_ascii_digit()) {
                        RecordErrorKind::Truncated(format!(
                            "expected 8 field rows, found {row} before {line:?}"
                        ))
                    } else {
                        RecordErrorKind::BadRow { row: row + 1, text: excerpt(line) }
                    };
                return Err((line_no, kind));
            }
            for (column, (cell, ch)) in cells.iter_mut().zip(line.chars()).enumerate() {
                *cell = ch
                    .to_digit(10)
                    .and_then(|d| u8::try_from(d).ok())
                    .filter(|&d| d <= 6)
                    .ok_or((
                        line_no,
                        RecordErrorKind::BadDigit { row: row + 1, column: column + 1, found: ch },
                    ))?;
            }
        }
        Field::from_grid(&grid).map_err(|e| {
            // The row of the cell at fault, else the field's first row.
            let row = e.cell().and_then(|cell| usize::try_from(cell.y).ok()).unwrap_or(0);
            (first_line + row, e.into())
        })
    }

    fn statistics(&mut self) -> ParseResult<Vec<(String, StatValue)>> {
        let mut text = String::new();
        let mut first = self.last_line + 1;
        while let Some((line_no, line)) = self.next_line() {
            if text.is_empty() {
                first = line_no;
            }
            text.push_str(line);
            text.push('\n');
            if line.trim_end().ends_with('}') {
                return parse_statistics(&text).map_err(|kind| (line_no, kind));
            }
        }
        Err((
            first,
            RecordErrorKind::Truncated("the statistics dictionary has no closing `}`".into()),
        ))
    }
}

fn is_grid_row(line: &str) -> bool {
    line.len() == SIDE as usize && line.bytes().all(|b| b.is_ascii_digit())
}

/// The key lines of one block, as read so far.
#[derive(Default)]
struct BlockKeys {
    reward: Option<i32>,
    end: Option<bool>,
    punch: Option<bool>,
    #[expect(clippy::option_option, reason = "absent line vs. a line saying no wall yet")]
    last_punched: Option<Option<Point>>,
    heading: Option<Heading>,
    policy: Option<u8>,
}

impl BlockKeys {
    fn read(&mut self, line: &str) -> Result<(), RecordErrorKind> {
        let (key, value) = if let Some(v) = line.strip_prefix("R=") {
            ("R", v)
        } else if let Some(v) = line.strip_prefix("end=") {
            ("end", v)
        } else if let Some((k, v)) = line.split_once(':') {
            match k {
                "punch" => ("punch", v),
                "pwall_pos" => ("pwall_pos", v),
                "direction" => ("direction", v),
                "Agent" => ("Agent", v),
                _ => return Err(RecordErrorKind::UnknownKey(excerpt(line))),
            }
        } else {
            return Err(RecordErrorKind::UnknownKey(excerpt(line)));
        };
        let value = value.trim();
        let bad = |expected| RecordErrorKind::BadValue { key, text: excerpt(value), expected };
        match key {
            "R" => set_once(&mut self.reward, key, value.parse().map_err(|_| bad("an integer"))?),
            "end" => {
                set_once(&mut self.end, key, parse_bool(value).ok_or_else(|| bad("True or False"))?)
            }
            "punch" => set_once(
                &mut self.punch,
                key,
                parse_bool(value).ok_or_else(|| bad("True or False"))?,
            ),
            "pwall_pos" => set_once(
                &mut self.last_punched,
                key,
                parse_wall(value).ok_or_else(|| bad("[x, y] or Point(x=.., y=..)"))?,
            ),
            "direction" => set_once(
                &mut self.heading,
                key,
                parse_direction(value).ok_or_else(|| bad("a unit step such as (0,-1)"))?,
            ),
            _ => set_once(
                &mut self.policy,
                "Agent",
                value.parse().ok().filter(|&p: &u8| p <= 2).ok_or_else(|| bad("0, 1 or 2"))?,
            ),
        }
    }

    fn finish(self, field: Field, block_line: usize) -> ParseResult<RecordedStep> {
        let missing = |key| (block_line, RecordErrorKind::MissingKey { key, block_line });
        Ok(RecordedStep {
            field,
            reward: self.reward.ok_or_else(|| missing("R"))?,
            end: self.end.ok_or_else(|| missing("end"))?,
            punch: self.punch.ok_or_else(|| missing("punch"))?,
            last_punched: self.last_punched.ok_or_else(|| missing("pwall_pos"))?,
            heading: self.heading.ok_or_else(|| missing("direction"))?,
            policy: self.policy,
            line: block_line,
        })
    }
}

fn set_once<T>(slot: &mut Option<T>, key: &'static str, value: T) -> Result<(), RecordErrorKind> {
    if slot.is_some() {
        return Err(RecordErrorKind::DuplicateKey { key });
    }
    *slot = Some(value);
    Ok(())
}

fn parse_bool(text: &str) -> Option<bool> {
    match text {
        "True" => Some(true),
        "False" => Some(false),
        _ => None,
    }
}

fn parse_pair(text: &str, open: &str, close: char) -> Option<(i32, i32)> {
    let inner = text.strip_prefix(open)?.strip_suffix(close)?;
    let (a, b) = inner.split_once(',')?;
    Some((a.trim().parse().ok()?, b.trim().parse().ok()?))
}

/// `[0, 0]` marks "no wall punched yet" (a corner, which can never be punched).
#[expect(clippy::option_option, reason = "unparsable vs. no wall punched yet")]
fn parse_wall(text: &str) -> Option<Option<Point>> {
    if let Some(inner) = text.strip_prefix("Point(").and_then(|t| t.strip_suffix(')')) {
        let (x, y) = inner.split_once(',')?;
        let x = x.trim().strip_prefix("x=")?.parse().ok()?;
        let y = y.trim().strip_prefix("y=")?.parse().ok()?;
        return Some(Some(Point::new(x, y)));
    }
    let (x, y) = parse_pair(text, "[", ']')?;
    Some((x, y) != (0, 0)).map(|punched| punched.then_some(Point::new(x, y)))
}

fn parse_direction(text: &str) -> Option<Heading> {
    let (dx, dy) = parse_pair(text, "(", ')')?;
    Heading::from_delta(dx, dy)
}

fn parse_statistics(text: &str) -> Result<Vec<(String, StatValue)>, RecordErrorKind> {
    let trimmed = text.trim();
    let body = trimmed
        .strip_prefix('{')
        .and_then(|t| t.strip_suffix('}'))
        .ok_or_else(|| RecordErrorKind::BadStatistic(excerpt(trimmed)))?;
    top_level_entries(body)
        .into_iter()
        .map(str::trim)
        .filter(|entry| !entry.is_empty())
        .map(|entry| {
            parse_statistic(entry).ok_or_else(|| RecordErrorKind::BadStatistic(excerpt(entry)))
        })
        .collect()
}

/// Splits a dictionary body at the commas outside quoted strings.
fn top_level_entries(body: &str) -> Vec<&str> {
    let mut entries = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, ch) in body.char_indices() {
        match ch {
            '\'' => quoted = !quoted,
            ',' if !quoted => {
                entries.push(&body[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    entries.push(&body[start..]);
    entries
}

fn parse_statistic(entry: &str) -> Option<(String, StatValue)> {
    let (key, value) = entry.split_once(':')?;
    let key = key.trim().strip_prefix('\'')?.strip_suffix('\'')?.to_owned();
    let value = value.trim();
    let value = if let Some(text) = value.strip_prefix('\'').and_then(|v| v.strip_suffix('\'')) {
        StatValue::Text(text.to_owned())
    } else if let Ok(v) = value.parse::<i64>() {
        StatValue::Int(v)
    } else {
        StatValue::Float(value.parse().ok().filter(|v: &f64| v.is_finite())?)
    };
    Some((key, value))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_STEPS: &str = "max_step_limit:2\n\
        66666666\n60312006\n60002006\n60034006\n60005006\n60010006\n60000006\n66666666\n\
        R=0\nend=False\npunch:False\npwall_pos:[0, 0]\ndirection:(0,-1)\nAgent:0\n\n\
        66666666\n60312006\n60004006\n60035006\n60000006\n60010006\n60000006\n66666666\n\
        R=-1\nend=False\npunch:False\npwall_pos:[0, 0]\ndirection:(0,-1)\nAgent:1\n\n\
        66666666\n60314006\n60005006\n60030006\n60000006\n60010006\n60000006\n66666666\n\
        R=-1\nend=True\npunch:False\npwall_pos:Point(x=7, y=6)\ndirection:(0,-1)\nAgent:1\n\n\
        {'good_fruits_eaten': 0,\n 'mean_reward': -1.0,\n 'termination_reason': 'timestep_limit_exceeded'}\n";

    fn error_of(text: &str) -> (usize, String) {
        let (line, kind) = Recording::parse(text).unwrap_err();
        (line, kind.to_string())
    }

    #[test]
    fn a_wrong_file_is_quoted_briefly_and_an_unreadable_one_has_no_line() {
        let (line, message) = error_of(&format!("frame, timestamp, {}\n", "x, ".repeat(200)));
        assert_eq!(line, 1);
        assert!(
            message
                .ends_with("\"frame, timestamp, x, x, x, x, x, x, x, x, x, x, x, x, x, x, ...\""),
            "{message}"
        );
        let missing = Recording::read(Path::new("no/such.record")).unwrap_err();
        assert!(
            missing.to_string().starts_with("no/such.record: cannot read the file"),
            "{missing}"
        );
    }

    #[test]
    fn parses_blocks_and_statistics() {
        let rec = Recording::parse(TWO_STEPS).unwrap();
        assert_eq!(rec.step_limit, 2);
        assert_eq!(rec.step_count(), 2);
        assert_eq!(rec.steps[1].reward, -1);
        assert_eq!(rec.steps[1].policy, Some(1));
        assert_eq!(rec.steps[2].last_punched, Some(Point::new(7, 6)));
        assert_eq!(rec.steps[0].last_punched, None);
        assert!(rec.steps[2].end);
        assert_eq!(rec.steps[1].line, 17);
        assert_eq!(rec.statistic("good_fruits_eaten"), Some(0));
        assert_eq!(rec.statistics[1], ("mean_reward".into(), StatValue::Float(-1.0)));
        assert_eq!(rec.statistics_line, Some(47));
    }

    #[test]
    fn writing_and_reading_round_trips() {
        let without_lines = |mut rec: Recording| {
            rec.steps.iter_mut().for_each(|s| s.line = 0);
            rec.statistics_line = None;
            rec
        };
        let rec = Recording::parse(TWO_STEPS).unwrap();
        let text = rec.to_legacy_text();
        let again = Recording::parse(&text).unwrap();
        assert_eq!(again.to_legacy_text(), text);
        assert_eq!(without_lines(again), without_lines(rec));
        assert!(text.ends_with("'termination_reason': 'timestep_limit_exceeded'}\n"));
    }

    #[test]
    fn accepts_crlf_and_pilot_blocks_without_agent() {
        let text =
            TWO_STEPS.replace("Agent:0\n", "").replace("Agent:1\n", "").replace('\n', "\r\n");
        let rec = Recording::parse(&text).unwrap();
        assert!(rec.steps.iter().all(|s| s.policy.is_none()));
    }

    #[test]
    fn names_the_line_of_each_mistake() {
        assert_eq!(error_of(&TWO_STEPS.replacen("60312006", "60312x06", 1)).0, 3);
        assert!(error_of(&TWO_STEPS.replacen("60312006", "60312x06", 1)).1.contains("'x'"));
        assert_eq!(error_of(&TWO_STEPS.replacen("60312006", "60312806", 1)).0, 3);
        let (line, message) = error_of(&TWO_STEPS.replacen("punch:False", "punsh:False", 1));
        assert_eq!(line, 12);
        assert!(message.contains("unknown key"), "{message}");
        let (line, message) = error_of(&TWO_STEPS.replacen("60034006", "60030006", 1));
        assert_eq!(line, 2);
        assert!(message.contains("bus heads"), "{message}");
        let (line, message) = error_of(&TWO_STEPS.replacen(
            "60010006\n60000006\n66666666\nR=-1\nend=False",
            "60010006\n60000006\n66066666\nR=-1\nend=False",
            1,
        ));
        assert_eq!(line, 24, "the row of the bad cell, not the field's first");
        assert!(message.contains("border"), "{message}");
        let (line, message) = error_of(&TWO_STEPS.replacen("end=True", "end=maybe", 1));
        assert_eq!(line, 41);
        assert!(message.contains("True or False"), "{message}");
        let (_, message) = error_of(&TWO_STEPS.replacen("R=-1\n", "", 1));
        assert!(message.contains("no `R` line"), "{message}");
        let (_, message) = error_of(&TWO_STEPS.replacen("max_step_limit:2", "max_step_limit:1", 1));
        assert!(message.contains("2 steps"), "{message}");
        let (_, message) = error_of("steps:200\n");
        assert!(message.contains("max_step_limit"), "{message}");
    }

    #[test]
    fn a_truncated_block_is_reported_where_it_ends() {
        let cut: String = TWO_STEPS.lines().take(20).flat_map(|l| [l, "\n"]).collect();
        let (line, message) = error_of(&cut);
        assert_eq!(line, 20);
        assert!(message.contains("truncated"), "{message}");
        let (_, message) = error_of(&TWO_STEPS[..TWO_STEPS.len() - 40]);
        assert!(message.contains("closing"), "{message}");
    }

    #[test]
    fn never_panics_on_mutated_text() {
        let bytes = TWO_STEPS.as_bytes();
        for i in 0..bytes.len() {
            for replacement in [b'9', b'\n', b':', b' ', b'{'] {
                let mut mutated = bytes.to_vec();
                mutated[i] = replacement;
                let _ = Recording::parse(&String::from_utf8_lossy(&mutated));
            }
            let _ = Recording::parse(&String::from_utf8_lossy(&bytes[..i]));
        }
    }
}
