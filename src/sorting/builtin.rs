//! The eight built-in trajectories: Cartesian key-frames for the fingertips, a
//! minimum-jerk time law between them, inverse kinematics at 40 Hz.

use super::arm::{self, Joints, READY, Unreachable, Vec3};
use super::table::{Table, TableObject};
use super::trajectory::{GRIPPER_OPEN, SAMPLE_HZ, Sample, Segment, Trajectory};

/// How far the gripper closes on an object.
const GRIP: f64 = 0.055;
/// Clearance above an object before descending to it.
const HOVER: f64 = 0.12;

/// One straight move of the fingertips (and the gripper) to a key-frame.
#[derive(Debug, Clone)]
struct Move {
    duration_s: f64,
    to: Vec3,
    gripper_to: f64,
    segment: Segment,
    target: Option<String>,
    on_track: bool,
    holding: Option<String>,
}

/// Builds a trajectory move by move, from the ready pose.
struct Script<'a> {
    table: &'a Table,
    moves: Vec<Move>,
    tip: Vec3,
    gripper: f64,
    holding: Option<String>,
}

impl<'a> Script<'a> {
    fn new(table: &'a Table) -> Self {
        Self {
            table,
            moves: Vec::new(),
            tip: arm::pose(&READY).tip(),
            gripper: GRIPPER_OPEN,
            holding: None,
        }
    }

    fn object(&self, id: &str) -> &'a TableObject {
        self.table.object(id).expect("the scripts name objects of the standard table")
    }

    fn go(
        &mut self,
        duration_s: f64,
        to: Vec3,
        segment: Segment,
        target: Option<&str>,
        on_track: bool,
    ) -> &mut Self {
        let gripper_to = self.gripper;
        self.moves.push(Move {
            duration_s,
            to,
            gripper_to,
            segment,
            target: target.map(str::to_owned),
            on_track,
            holding: self.holding.clone(),
        });
        self.tip = to;
        self
    }

    fn gripper(
        &mut self,
        duration_s: f64,
        opening: f64,
        segment: Segment,
        target: Option<&str>,
        on_track: bool,
    ) -> &mut Self {
        let tip = self.tip;
        self.go(duration_s, tip, segment, target, on_track);
        if let Some(last) = self.moves.last_mut() {
            last.gripper_to = opening;
        }
        self.gripper = opening;
        self
    }

    /// Heads for an object, `share` of the way to hovering over it.
    fn reach(&mut self, id: &str, share: f64, on_track: bool) -> &mut Self {
        let object = self.object(id);
        let above = [object.x, object.y, object.height / 2.0 + HOVER];
        let to = std::array::from_fn(|i| self.tip[i] + share * (above[i] - self.tip[i]));
        self.go(1.8 * share.max(0.4), to, Segment::Reach, Some(id), on_track)
    }

    /// Descends onto an object, closes on it and lifts it.
    fn pick(&mut self, id: &str, on_track: bool) -> &mut Self {
        let object = self.object(id);
        let (x, y, z) = (object.x, object.y, object.height / 2.0);
        self.reach(id, 1.0, on_track);
        self.go(0.8, [x, y, z], Segment::Grasp, Some(id), on_track);
        self.gripper(0.5, GRIP, Segment::Grasp, Some(id), on_track);
        self.holding = Some(id.to_owned());
        self.go(0.7, [x, y, z + 0.15], Segment::Grasp, Some(id), on_track)
    }

    /// Carries what it holds to hover over `spot`, then lowers it to `drop_height`.
    fn carry(
        &mut self,
        spot: [f64; 2],
        lift: f64,
        drop_height: f64,
        target: Option<&str>,
        on_track: bool,
    ) -> &mut Self {
        self.go(2.0, [spot[0], spot[1], lift], Segment::Transfer, target, on_track);
        self.go(0.6, [spot[0], spot[1], drop_height], Segment::Place, target, on_track)
    }

    /// Opens the gripper: what it held is let go.
    fn release(&mut self, on_track: bool) -> &mut Self {
        let target = self.moves.last().and_then(|m| m.target.clone());
        self.holding = None;
        self.gripper(0.4, GRIPPER_OPEN, Segment::Place, target.as_deref(), on_track)
    }

    /// Puts what it holds into the bin.
    fn recycle(&mut self, on_track: bool) -> &mut Self {
        let bin = &self.table.bin;
        let height = self.holding.as_deref().map_or(0.1, |id| self.object(id).height);
        let over = bin.height + height / 2.0;
        self.carry([bin.x, bin.y], over + 0.15, over + 0.05, Some("bin"), on_track);
        self.release(on_track)
    }

    fn retract(&mut self, on_track: bool) -> &mut Self {
        let ready = arm::pose(&READY).tip();
        self.go(1.6, ready, Segment::Retract, None, on_track)
    }

    /// Samples the moves at 40 Hz and solves each sample's joints.
    fn trajectory(&self, id: &str) -> Result<Trajectory, Unreachable> {
        let mut samples = Vec::new();
        let mut joints: Joints = READY;
        let (mut tip, mut gripper) = (arm::pose(&READY).tip(), GRIPPER_OPEN);
        let mut start_s = 0.0;
        for m in &self.moves {
            let end_s = start_s + m.duration_s;
            while (samples.len() as f64) / SAMPLE_HZ < end_s - 1e-9 {
                let time_s = samples.len() as f64 / SAMPLE_HZ;
                let s = minimum_jerk((time_s - start_s) / m.duration_s);
                let at = std::array::from_fn(|i| tip[i] + s * (m.to[i] - tip[i]));
                joints = arm::reach(at, &joints)?;
                samples.push(Sample {
                    time_s,
                    joints,
                    gripper_m: gripper + s * (m.gripper_to - gripper),
                    attached: m.holding.clone(),
                    segment: m.segment,
                    target: m.target.clone(),
                    on_track: m.on_track,
                    reward: 0,
                });
            }
            (tip, gripper, start_s) = (m.to, m.gripper_to, end_s);
        }
        let mut trajectory = Trajectory { id: id.to_owned(), samples };
        let rewards: Vec<i32> = (0..trajectory.samples.len())
            .map(|i| trajectory.released_reward(i, self.table))
            .collect();
        for (sample, reward) in trajectory.samples.iter_mut().zip(rewards) {
            sample.reward = reward;
        }
        Ok(trajectory)
    }
}

/// `10 t^3 - 15 t^4 + 6 t^5`: zero velocity and acceleration at both ends.
fn minimum_jerk(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// Writes one trajectory's moves.
type Scripted = fn(&mut Script);

/// The built-in trajectories, each with the name a session states it was read from
/// (`built-in ID.csv`).
pub fn builtin_named() -> Result<Vec<(Trajectory, String)>, Unreachable> {
    Ok(builtin()?
        .into_iter()
        .map(|trajectory| {
            let file = format!("built-in {}.csv", trajectory.id);
            (trajectory, file)
        })
        .collect())
}

/// The eight trajectories on [`Table::standard`], covering the paper's outcomes.
pub fn builtin() -> Result<Vec<Trajectory>, Unreachable> {
    let table = &Table::standard();
    let scripts: [(&str, Scripted); 8] = [
        ("recycle-can", |s| {
            s.pick("can-a", true).recycle(true).retract(true);
        }),
        ("wrong-then-can", |s| {
            s.reach("bottle", 1.0, false)
                .retract(true)
                .pick("can-b", true)
                .recycle(true)
                .retract(true);
        }),
        ("recycle-bottle", |s| {
            s.pick("bottle", false).recycle(false).retract(false);
        }),
        ("can-then-cup", |s| {
            s.reach("can-a", 0.6, true).pick("cup", false).recycle(false).retract(false);
        }),
        ("put-can-back", |s| {
            let can = s.object("can-b");
            let (x, y, z) = (can.x, can.y, can.height / 2.0);
            s.pick("can-b", true)
                .carry([x, y], z + 0.15, z, Some("can-b"), false)
                .release(false)
                .retract(false);
        }),
        ("drop-beside-bin", |s| {
            let bin = s.table.bin.clone();
            let spot = [bin.x + bin.depth / 2.0 + 0.12, bin.y];
            s.pick("can-a", true)
                .carry(spot, bin.height + 0.2, bin.height + 0.1, Some("bin"), false)
                .release(false)
                .retract(false);
        }),
        ("recycle-other-can", |s| {
            s.pick("can-b", true).recycle(true).retract(true);
        }),
        ("put-cup-back", |s| {
            let cup = s.object("cup");
            let (x, y, z) = (cup.x, cup.y, cup.height / 2.0);
            s.pick("cup", false)
                .carry([x, y], z + 0.15, z, Some("cup"), true)
                .release(true)
                .retract(true);
        }),
    ];
    scripts
        .into_iter()
        .map(|(id, write)| {
            let mut script = Script::new(table);
            write(&mut script);
            script.trajectory(id)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_jerk_starts_and_ends_at_rest() {
        assert!(minimum_jerk(0.0).abs() < 1e-15);
        assert!((minimum_jerk(1.0) - 1.0).abs() < 1e-15);
        assert!((minimum_jerk(0.5) - 0.5).abs() < 1e-12);
        let h = 1e-6;
        assert!((minimum_jerk(h) / h).abs() < 1e-6);
    }

    #[test]
    fn the_eight_cover_the_paper_outcomes_and_pass_their_checks() {
        let table = Table::standard();
        let trajectories = builtin().unwrap();
        let returns: Vec<i32> = trajectories.iter().map(Trajectory::total_return).collect();
        assert_eq!(returns, [2, 2, -1, -1, 0, 0, 2, 0]);
        for trajectory in &trajectories {
            trajectory.check(&table).unwrap();
            assert!(trajectory.duration_s() < 20.0, "{}", trajectory.id);
            let targets: std::collections::BTreeSet<_> = trajectory
                .samples
                .iter()
                .filter_map(|s| s.target.as_deref())
                .filter(|t| *t != "bin")
                .collect();
            assert!((1..=2).contains(&targets.len()), "{}: {targets:?}", trajectory.id);
            let fastest = trajectory
                .samples
                .windows(2)
                .flat_map(|pair| {
                    pair[0].joints.iter().zip(pair[1].joints).map(|(a, b)| (a - b).abs())
                })
                .fold(0.0, f64::max);
            // The Panda's slowest joints turn at 2.61 rad/s: 0.065 rad per 40 Hz sample.
            assert!(fastest * SAMPLE_HZ < 2.61, "{}: {} rad/s", trajectory.id, fastest * SAMPLE_HZ);
        }
    }
}
