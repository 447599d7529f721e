//! A robot trajectory as a lab exports it from its joint log: samples at 40 Hz of time,
//! the 7 joint angles and the gripper opening, plus the object held, the segment (for
//! display only) and the reward events.
//!
//! ```text
//! time_s,q1,q2,q3,q4,q5,q6,q7,gripper_m,attached,segment,target,on_track,reward
//! 0.000000,0.000000,-0.785000,...,0.080000,,reach,can-a,true,0
//! ```
//! `attached` is the id of the object in the gripper (empty for none); `target` what the
//! segment heads for (an object id, `bin`, or empty); `on_track` whether the segment's
//! projected outcome is the best one; `reward` is non-zero only on the sample where an
//! object is let go over the bin.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::arm::{self, JOINTS, Joints, LIMITS, Vec3};
use super::table::Table;
use crate::timeline::{EventKind, TimedEvent, Timeline};

/// Samples per second.
pub const SAMPLE_HZ: f64 = 40.0;
/// The gripper's widest opening (metres).
pub const GRIPPER_OPEN: f64 = 0.08;

const HEADER: [&str; 14] = [
    "time_s",
    "q1",
    "q2",
    "q3",
    "q4",
    "q5",
    "q6",
    "q7",
    "gripper_m",
    "attached",
    "segment",
    "target",
    "on_track",
    "reward",
];
const COLUMNS: usize = HEADER.len();

/// The phases of a pick-and-place motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Segment {
    Reach,
    Grasp,
    Transfer,
    Place,
    Retract,
}

impl Segment {
    pub const ALL: [Self; 5] =
        [Self::Reach, Self::Grasp, Self::Transfer, Self::Place, Self::Retract];

    pub fn name(self) -> &'static str {
        match self {
            Self::Reach => "reach",
            Self::Grasp => "grasp",
            Self::Transfer => "transfer",
            Self::Place => "place",
            Self::Retract => "retract",
        }
    }
}

/// One sample of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub joints: Joints,
    pub gripper_m: f64,
    pub attached: Option<String>,
    pub segment: Segment,
    /// An object id, `bin`, or `None`.
    pub target: Option<String>,
    pub on_track: bool,
    pub reward: i32,
}

/// A whole trajectory; its id is the file's stem.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub id: String,
    pub samples: Vec<Sample>,
}

/// A trajectory file that cannot be used; names the file and, where it can, the line.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Line { path: PathBuf, line: usize, message: String },
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
}

/// Where an object is at some moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    OnTable,
    InGripper,
    InBin,
}

/// Something the observer can see happen.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotEvent {
    /// The arm starts heading for `object`, or carrying it to the bin when `bin`,
    /// arriving at `until_s`.
    Heads {
        object: String,
        bin: bool,
        until_s: f64,
    },
    Grasps {
        object: String,
    },
    /// The object is let go: into the bin (with its reward) or onto the table.
    Releases {
        object: String,
        into_bin: bool,
        reward: i32,
    },
    /// The arm gives up what it was heading for, or puts back what it held.
    ChangesPlan,
}

impl Trajectory {
    /// Reads a trajectory file (not yet checked against a table).
    pub fn read(path: &Path) -> Result<Self, TrajectoryError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| TrajectoryError::Io { path: path.to_owned(), source })?;
        let id = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::parse(id, &text).map_err(|(line, message)| match line {
            0 => TrajectoryError::File { path: path.to_owned(), message },
            line => TrajectoryError::Line { path: path.to_owned(), line, message },
        })
    }

    /// Parses a trajectory's text; errors carry the 1-based line (0: the whole file).
    pub fn parse(id: String, text: &str) -> Result<Self, (usize, String)> {
        let mut lines = text.lines().enumerate();
        let header = lines.next().map(|(_, l)| l.trim_end_matches('\r')).unwrap_or_default();
        if header.split(',').map(str::trim).ne(HEADER.iter().copied()) {
            return Err((1, format!("the header must be `{}`", HEADER.join(","))));
        }
        let samples = lines
            .filter(|(_, line)| !line.trim().is_empty())
            .map(|(index, line)| {
                parse_sample(line.trim_end_matches('\r')).map_err(|m| (index + 1, m))
            })
            .collect::<Result<Vec<_>, _>>()?;
        if samples.len() < 2 {
            return Err((0, "a trajectory needs at least two samples".to_owned()));
        }
        Ok(Self { id, samples })
    }

    /// The file text: the header, then one line per sample.
    pub fn to_csv(&self) -> String {
        let mut out = HEADER.join(",") + "\n";
        for s in &self.samples {
            let _ = write!(out, "{:.6}", s.time_s);
            for q in s.joints {
                let _ = write!(out, ",{q:.6}");
            }
            let _ = writeln!(
                out,
                ",{:.6},{},{},{},{},{}",
                s.gripper_m,
                s.attached.as_deref().unwrap_or(""),
                s.segment.name(),
                s.target.as_deref().unwrap_or(""),
                s.on_track,
                s.reward
            );
        }
        out
    }

    pub fn duration_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.time_s)
    }

    /// The sum of the rewards.
    pub fn total_return(&self) -> i32 {
        self.samples.iter().map(|s| s.reward).sum()
    }

    /// The return earned up to and including `time_s`.
    pub fn return_at(&self, time_s: f64) -> i32 {
        self.samples[..self.shown_by(time_s)].iter().map(|s| s.reward).sum()
    }

    /// Checks the trajectory against the rules and `table`: a steady 40 Hz clock from 0,
    /// joints within the limits, objects that exist, and reward exactly where an object
    /// is let go over the bin (its kind's reward), at most one such event. Errors carry
    /// the line (the header is line 1).
    pub fn check(&self, table: &Table) -> Result<(), (usize, String)> {
        let line = |index: usize| index + 2;
        let mut rewarded = 0;
        for (index, sample) in self.samples.iter().enumerate() {
            let expected = index as f64 / SAMPLE_HZ;
            if (sample.time_s - expected).abs() > 1e-4 {
                return Err((
                    line(index),
                    format!("time {} s, expected {expected:.6} s (40 Hz from 0)", sample.time_s),
                ));
            }
            check_joints(&sample.joints).map_err(|m| (line(index), m))?;
            if !(0.0..=GRIPPER_OPEN + 1e-9).contains(&sample.gripper_m) {
                return Err((
                    line(index),
                    format!(
                        "gripper opening {} m is outside 0 to {GRIPPER_OPEN}",
                        sample.gripper_m
                    ),
                ));
            }
            for id in [&sample.attached, &sample.target].into_iter().flatten() {
                if id != "bin" && table.object(id).is_none() {
                    return Err((line(index), format!("no object {id:?} on the table")));
                }
            }
            let expected_reward = self.released_reward(index, table);
            if sample.reward != expected_reward {
                return Err((
                    line(index),
                    format!("reward {}, but the rules give {expected_reward} here", sample.reward),
                ));
            }
            rewarded += usize::from(sample.reward != 0);
        }
        if rewarded > 1 {
            return Err((0, format!("{rewarded} reward events; a trajectory has at most one")));
        }
        Ok(())
    }

    /// The reward of sample `index`: an object's, if it is let go over the bin there.
    pub(super) fn released_reward(&self, index: usize, table: &Table) -> i32 {
        let Some(object) = self.released_at(index) else { return 0 };
        let over_bin = table.bin.covers(arm::pose(&self.samples[index].joints).tip());
        match table.object(object) {
            Some(object) if over_bin => object.kind.binned_reward(),
            _ => 0,
        }
    }

    /// The object let go at sample `index`, if any.
    pub fn released_at(&self, index: usize) -> Option<&str> {
        let before = self.samples.get(index.checked_sub(1)?)?.attached.as_deref()?;
        (self.samples[index].attached.as_deref() != Some(before)).then_some(before)
    }

    /// Every object's position and placement at `time_s`: where it started, in the
    /// gripper, or where it was last let go (only those samples' poses are computed).
    pub fn scene_at(&self, table: &Table, time_s: f64) -> Vec<(String, Vec3, Placement)> {
        let shown = &self.samples[..self.shown_by(time_s)];
        let tip = |sample: &Sample| arm::pose(&sample.joints).tip();
        table
            .objects
            .iter()
            .map(|object| {
                let held = |s: &Sample| s.attached.as_deref() == Some(object.id.as_str());
                let (position, placement) = match shown.iter().rposition(held) {
                    None => (object.position(), Placement::OnTable),
                    Some(last) if last + 1 == shown.len() => {
                        let [x, y, z] = tip(&shown[last]);
                        ([x, y, (z - object.height / 2.0).max(0.0)], Placement::InGripper)
                    }
                    Some(last) => {
                        let at = tip(&shown[last + 1]);
                        let placement = if table.bin.covers(at) {
                            Placement::InBin
                        } else {
                            Placement::OnTable
                        };
                        ([at[0], at[1], 0.0], placement)
                    }
                };
                (object.id.clone(), position, placement)
            })
            .collect()
    }

    /// How many samples have been shown by `time_s`.
    fn shown_by(&self, time_s: f64) -> usize {
        self.samples.iter().take_while(|s| s.time_s <= time_s + 1e-9).count()
    }

    /// What the observer sees happen, in order, with times.
    pub fn events(&self, table: &Table) -> Vec<(f64, RobotEvent)> {
        let mut events = Vec::new();
        for index in 0..self.samples.len() {
            let time = self.samples[index].time_s;
            let mut push = |event| events.push((time, event));
            self.hand_events(index, table, &mut push);
            self.segment_events(index, &mut push);
        }
        events
    }

    /// What the gripper does at sample `index`: let an object go (a plan change when not
    /// into the bin), or take one.
    fn hand_events(&self, index: usize, table: &Table, push: &mut impl FnMut(RobotEvent)) {
        let sample = &self.samples[index];
        if let Some(object) = self.released_at(index) {
            let into_bin = table.bin.covers(arm::pose(&sample.joints).tip());
            let reward = sample.reward;
            push(RobotEvent::Releases { object: object.to_owned(), into_bin, reward });
            if !into_bin {
                push(RobotEvent::ChangesPlan);
            }
        }
        let before = index.checked_sub(1).and_then(|i| self.samples[i].attached.as_ref());
        if let Some(object) = sample.attached.as_ref().filter(|&held| before != Some(held)) {
            push(RobotEvent::Grasps { object: object.clone() });
        }
    }

    /// A segment starting at sample `index`: a reach given up (a plan change), and where
    /// the arm now heads.
    fn segment_events(&self, index: usize, push: &mut impl FnMut(RobotEvent)) {
        let sample = &self.samples[index];
        let previous = index.checked_sub(1).map(|i| &self.samples[i]);
        if previous.is_some_and(|p| p.segment == sample.segment && p.target == sample.target) {
            return;
        }
        let abandoned = previous.is_some_and(|p| {
            p.segment == Segment::Reach && p.target.is_some() && sample.segment != Segment::Grasp
        });
        if abandoned {
            push(RobotEvent::ChangesPlan);
        }
        if let (Segment::Reach | Segment::Transfer, Some(target)) = (sample.segment, &sample.target)
        {
            let (object, bin) = match (target.as_str(), &sample.attached) {
                ("bin", Some(held)) => (held.clone(), true),
                (id, _) => (id.to_owned(), false),
            };
            push(RobotEvent::Heads { object, bin, until_s: self.segment_end(index) });
        }
    }

    /// When the segment running at sample `index` ends.
    fn segment_end(&self, index: usize) -> f64 {
        let here = &self.samples[index];
        self.samples[index..]
            .iter()
            .find(|s| s.segment != here.segment || s.target != here.target)
            .map_or(self.duration_s(), |s| s.time_s)
    }

    /// The trajectory as the simulated observer perceives it: rewards when an object
    /// lands in the bin, anticipation while the arm heads for an object (worth what it
    /// would earn in the bin) or carries one to the bin, and plan changes.
    pub fn timeline(&self, table: &Table) -> Timeline {
        let worth = |id: &str| table.object(id).map_or(0.0, |o| f64::from(o.kind.binned_reward()));
        let events = self
            .events(table)
            .into_iter()
            .filter_map(|(time_s, event)| {
                let kind = match event {
                    RobotEvent::Releases { reward, .. } if reward != 0 => {
                        EventKind::Reward { value: f64::from(reward) }
                    }
                    RobotEvent::Heads { object, until_s, .. } => {
                        EventKind::Anticipation { value: worth(&object), arrival_s: until_s }
                    }
                    RobotEvent::ChangesPlan => EventKind::PlanChange,
                    RobotEvent::Releases { .. } | RobotEvent::Grasps { .. } => return None,
                };
                Some(TimedEvent { time_s, kind })
            })
            .collect();
        Timeline::new(self.duration_s(), events)
    }
}

fn check_joints(joints: &Joints) -> Result<(), String> {
    for (j, (&q, &(low, high))) in joints.iter().zip(&LIMITS).enumerate() {
        if !(low - 1e-6..=high + 1e-6).contains(&q) {
            return Err(format!(
                "q{} = {q} rad is outside the joint's limits [{low}, {high}]",
                j + 1
            ));
        }
    }
    Ok(())
}

fn parse_sample(line: &str) -> Result<Sample, String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() != COLUMNS {
        return Err(format!("{} fields, expected {COLUMNS}", fields.len()));
    }
    let number = |i: usize| -> Result<f64, String> {
        fields[i].parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
            format!("column `{}`: {:?} is not a finite number", HEADER[i], fields[i])
        })
    };
    let mut joints = [0.0; JOINTS];
    for (j, q) in joints.iter_mut().enumerate() {
        *q = number(1 + j)?;
    }
    let id = |i: usize| (!fields[i].is_empty()).then(|| fields[i].to_owned());
    let segment = Segment::ALL.into_iter().find(|s| s.name() == fields[10]).ok_or_else(|| {
        format!(
            "column `segment`: {:?} is not reach, grasp, transfer, place or retract",
            fields[10]
        )
    })?;
    let on_track = match fields[12] {
        "true" => true,
        "false" => false,
        other => return Err(format!("column `on_track`: {other:?} is not true or false")),
    };
    let reward = fields[13]
        .parse()
        .map_err(|_| format!("column `reward`: {:?} is not an integer", fields[13]))?;
    Ok(Sample {
        time_s: number(0)?,
        joints,
        gripper_m: number(8)?,
        attached: id(9),
        segment,
        target: id(11),
        on_track,
        reward,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sorting::builtin::builtin;

    fn named(id: &str) -> Trajectory {
        builtin().unwrap().into_iter().find(|t| t.id == id).unwrap()
    }

    fn kinds(trajectory: &Trajectory) -> Vec<String> {
        trajectory
            .timeline(&Table::standard())
            .events
            .iter()
            .map(|e| match e.kind {
                EventKind::Reward { value } => format!("reward {value}"),
                EventKind::Anticipation { value, .. } => format!("heads {value}"),
                EventKind::PlanChange => "plan change".to_owned(),
            })
            .collect()
    }

    #[test]
    fn the_observer_sees_rewards_anticipation_and_plan_changes() {
        assert_eq!(kinds(&named("recycle-can")), ["heads 2", "heads 2", "reward 2"]);
        assert_eq!(
            kinds(&named("can-then-cup")),
            ["heads 2", "plan change", "heads -1", "heads -1", "reward -1"]
        );
        assert_eq!(kinds(&named("drop-beside-bin")), ["heads 2", "heads 2", "plan change"]);
        assert_eq!(
            kinds(&named("wrong-then-can")),
            ["heads -1", "plan change", "heads 2", "heads 2", "reward 2"]
        );
    }

    #[test]
    fn objects_follow_the_gripper_and_land_where_let_go() {
        let table = Table::standard();
        let trajectory = named("recycle-can");
        let placement = |t: f64| {
            trajectory.scene_at(&table, t).into_iter().find(|(id, ..)| id == "can-a").unwrap().2
        };
        assert_eq!(placement(0.0), Placement::OnTable);
        let carried = trajectory.samples.iter().find(|s| s.segment == Segment::Transfer).unwrap();
        assert_eq!(placement(carried.time_s), Placement::InGripper);
        assert_eq!(placement(trajectory.duration_s()), Placement::InBin);
        assert_eq!(trajectory.return_at(carried.time_s), 0);
        assert_eq!(trajectory.return_at(trajectory.duration_s()), 2);
    }

    #[test]
    fn the_file_round_trips_to_its_precision() {
        let trajectory = named("put-cup-back");
        let again = Trajectory::parse(trajectory.id.clone(), &trajectory.to_csv()).unwrap();
        assert_eq!(again.to_csv(), trajectory.to_csv());
        again.check(&Table::standard()).unwrap();
    }

    #[test]
    fn bad_files_name_the_line_and_the_column() {
        let text = named("recycle-can").to_csv();
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        lines[3] = lines[3].replacen(",-0.", ",x0.", 1);
        let error = Trajectory::parse("t".into(), &lines.join("\n")).unwrap_err();
        assert_eq!(error.0, 4);
        assert!(error.1.contains("is not a finite number"), "{}", error.1);
        let error = Trajectory::parse("t".into(), "time_s,q1\n").unwrap_err();
        assert_eq!(error.0, 1);
        let table = Table::standard();
        let mut wrong = named("recycle-can");
        let binned = wrong.samples.iter().position(|s| s.reward != 0).unwrap();
        wrong.samples[binned].reward = 0;
        assert_eq!(wrong.check(&table).unwrap_err().0, binned + 2);
        let mut skipped = named("recycle-can");
        skipped.samples.remove(5);
        assert_eq!(skipped.check(&table).unwrap_err().0, 7);
    }

    #[test]
    fn never_panics_on_mutated_text() {
        let mut trajectory = named("recycle-can");
        trajectory.samples.truncate(6);
        let text = trajectory.to_csv();
        let table = Table::standard();
        let bytes = text.as_bytes();
        for i in 0..bytes.len() {
            for replacement in [b'9', b'\n', b',', b'-', b'e', b' '] {
                let mut mutated = bytes.to_vec();
                mutated[i] = replacement;
                if let Ok(parsed) =
                    Trajectory::parse("t".into(), &String::from_utf8_lossy(&mutated))
                {
                    let _ = parsed.check(&table);
                    let _ = parsed.timeline(&table);
                    let _ = parsed.scene_at(&table, 0.1);
                }
            }
            let _ = Trajectory::parse("t".into(), &String::from_utf8_lossy(&bytes[..i]));
        }
    }
}
