//! Reaction frames in, belief updates out: each pickup waits until the window around
//! the pooled frame it falls in is complete, then the mapping's class probabilities on
//! that window update the belief in O(6).

use std::collections::VecDeque;

use super::OnlineError;
use crate::inference::{Belief, UpdateRule};
use crate::mapping::MappingError;
use crate::mapping::config::Target;
use crate::mapping::model::{NetInput, ReactionNet, probabilities};
use crate::reactions::features::{FeatureExtractor, PooledFrame, Stride};
use crate::reactions::openface::Frame;
use crate::reactions::windows::{self, WindowSpec, event_frame};
use crate::robotaxi::ObjectKind;

/// A pickup whose evidence is not complete yet.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    step: usize,
    kind: ObjectKind,
    /// When it was shown (window evidence) or when the detector is read (the authors'),
    /// seconds on the session clock.
    at_s: f64,
}

/// What reactions a pickup's update is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Evidence {
    /// The window around the pooled frame the pickup falls in, once complete.
    Window,
    /// The authors' live detector: the mean of its `outputs` newest outputs at the time
    /// it is read, each on the window ending at one pooled frame.
    LatestOutputs { outputs: usize },
}

/// Outputs the authors' online agent averaged.
pub const AUTHORS_OUTPUTS: usize = 4;

/// One pickup taken into the belief.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeliefUpdate {
    /// The step at which the object was taken.
    pub step: usize,
    pub kind: ObjectKind,
    /// The mapping's `[P(-5), P(-1), P(+6)]` on the pickup's window.
    pub probabilities: [f64; 3],
    /// The OpenFace frame number of the window's anchor.
    pub anchor_frame: u64,
}

/// The reaction side of online learning: pooled frames, the pickups waiting for their
/// window, the mapping and the belief.
#[derive(Debug)]
pub struct Learner {
    net: ReactionNet,
    evidence: Evidence,
    window: WindowSpec,
    extractor: FeatureExtractor,
    frames: Vec<PooledFrame>,
    pending: VecDeque<Pending>,
    belief: Belief,
    /// Session clock minus reaction clock, once known.
    offset_s: Option<f64>,
    /// Pickups shown before the first pooled frame: no window can hold them.
    unplaced: usize,
}

impl Learner {
    /// A learner over `net` (a reward-class mapping) with frames pooled every `stride`
    /// rows, starting from a uniform belief updated by `rule`.
    pub fn new(net: ReactionNet, stride: Stride, rule: UpdateRule) -> Result<Self, OnlineError> {
        if net.target() != Target::Reward {
            return Err(MappingError::Protocol(format!(
                "online learning needs a mapping to reward classes; this one predicts `{}`",
                net.target().name()
            ))
            .into());
        }
        Ok(Self {
            evidence: Evidence::Window,
            window: net.window(),
            net,
            extractor: FeatureExtractor::new(stride),
            frames: Vec::new(),
            pending: VecDeque::new(),
            belief: Belief::uniform(rule),
            offset_s: None,
            unplaced: 0,
        })
    }

    /// The authors' online learner (INFERENCE.md): each update reads their live
    /// detector, the mean of its [`AUTHORS_OUTPUTS`] newest outputs (one per pooled frame,
    /// on the window ending there), and multiplies the belief by `exp(P)`.
    pub fn authors(net: ReactionNet, stride: Stride) -> Result<Self, OnlineError> {
        Ok(Self {
            evidence: Evidence::LatestOutputs { outputs: AUTHORS_OUTPUTS },
            ..Self::new(net, stride, UpdateRule::AuthorsOnline)?
        })
    }

    /// Notes a pickup of `kind` at `step`, at `at_s` on the session clock: when it was
    /// shown, or for [`Learner::authors`] when the detector is read. Pickups must come in
    /// that time's order.
    pub fn pickup(&mut self, step: usize, kind: ObjectKind, at_s: f64) {
        self.pending.push_back(Pending { step, kind, at_s });
    }

    /// How the reaction clock relates to the session clock: session time minus OpenFace
    /// time (0 when both start together, as the simulated clock does). Pickups wait
    /// until it is known; the estimate at the next frame places them. A non-finite
    /// offset is ignored.
    pub fn set_clock_offset(&mut self, offset_s: f64) {
        if offset_s.is_finite() {
            self.offset_s = Some(offset_s);
        }
    }

    /// OpenFace started over: its new frames count from a new clock, so the pooled
    /// frames so far are let go and pickups wait for the new clock's offset.
    pub fn restart(&mut self) {
        self.extractor = FeatureExtractor::new(self.extractor.stride());
        self.frames.clear();
        self.offset_s = None;
    }

    /// The frames pooled so far (since the last restart), in time order.
    pub fn pooled_frames(&self) -> &[PooledFrame] {
        &self.frames
    }

    /// Takes the next OpenFace row; returns the updates whose window it completed.
    pub fn push_frame(&mut self, frame: &Frame) -> Result<Vec<BeliefUpdate>, OnlineError> {
        if let Some(pooled) = self.extractor.push(frame) {
            self.frames.push(pooled);
        }
        self.take_ready()
    }

    /// The updates of every pending pickup whose evidence is complete, oldest first.
    fn take_ready(&mut self) -> Result<Vec<BeliefUpdate>, OnlineError> {
        match self.evidence {
            Evidence::Window => self.take_windows(),
            Evidence::LatestOutputs { outputs } => self.take_latest_outputs(outputs),
        }
    }

    fn take_windows(&mut self) -> Result<Vec<BeliefUpdate>, OnlineError> {
        let mut updates = Vec::new();
        let Some(offset_s) = self.offset_s else { return Ok(updates) };
        while let Some(&pending) = self.pending.front() {
            let time_s = pending.at_s - offset_s;
            let reached = self.frames.last().is_some_and(|last| last.timestamp >= time_s);
            if !reached {
                break;
            }
            let Some(anchor) = event_frame(&self.frames, time_s) else {
                self.pending.pop_front();
                self.unplaced += 1;
                continue;
            };
            if anchor + self.window.after >= self.frames.len() {
                break;
            }
            self.pending.pop_front();
            let probabilities = self.classify(anchor)?;
            updates.push(self.update(pending, probabilities, anchor)?);
        }
        Ok(updates)
    }

    /// Reads the detector for every pending pickup whose reading time a later pooled
    /// frame has passed: its outputs are those of the newest frames up to that time.
    fn take_latest_outputs(&mut self, outputs: usize) -> Result<Vec<BeliefUpdate>, OnlineError> {
        let mut updates = Vec::new();
        let Some(offset_s) = self.offset_s else { return Ok(updates) };
        while let Some(&pending) = self.pending.front() {
            let time_s = pending.at_s - offset_s;
            if !self.frames.last().is_some_and(|last| last.timestamp > time_s) {
                break;
            }
            self.pending.pop_front();
            let newest = self.frames.partition_point(|f| f.timestamp <= time_s);
            let anchors: Vec<usize> = (newest.saturating_sub(outputs)..newest)
                .filter_map(|last| last.checked_sub(self.window.after))
                .collect();
            let Some(&anchor) = anchors.last() else {
                self.unplaced += 1;
                continue;
            };
            let mut mean = [0.0; 3];
            for &a in &anchors {
                for (sum, p) in mean.iter_mut().zip(self.classify(a)?) {
                    *sum += p / anchors.len() as f64;
                }
            }
            updates.push(self.update(pending, normalised_sum(mean), anchor)?);
        }
        Ok(updates)
    }

    fn update(
        &mut self,
        pending: Pending,
        probabilities: [f64; 3],
        anchor: usize,
    ) -> Result<BeliefUpdate, OnlineError> {
        self.belief.update(pending.kind, probabilities)?;
        Ok(BeliefUpdate {
            step: pending.step,
            kind: pending.kind,
            probabilities,
            anchor_frame: self.frames[anchor].frame,
        })
    }

    /// The mapping's class probabilities on the window around `anchor`, cut as training
    /// cuts it (edge windows repeat the first frame).
    fn classify(&self, anchor: usize) -> Result<[f64; 3], OnlineError> {
        let cut = windows::window(&self.frames, anchor, self.window).ok_or_else(|| {
            MappingError::Protocol(format!("no window around pooled frame {anchor}"))
        })?;
        let to_f32 = |values: &[f64]| values.iter().map(|&v| v as f32).collect();
        let input = NetInput::new(to_f32(&cut.fau), to_f32(&cut.head), self.net.window())?;
        let output = self.net.classify(&input)?;
        let [row] = probabilities(&output)[..] else {
            return Err(MappingError::Protocol("one window gave several outputs".into()).into());
        };
        Ok(normalised(row))
    }

    pub fn belief(&self) -> &Belief {
        &self.belief
    }

    /// Pickups still waiting for the end of their window.
    pub fn waiting(&self) -> usize {
        self.pending.len()
    }

    /// Pickups no reactions could be found for: shown before the first pooled frame, or
    /// read before the detector had any output.
    pub fn unplaced(&self) -> usize {
        self.unplaced
    }

    /// Pooled frames so far.
    pub fn frames(&self) -> &[PooledFrame] {
        &self.frames
    }

    /// The mapping's window: its look-ahead is what each pickup waits for.
    pub fn window(&self) -> WindowSpec {
        self.window
    }
}

/// Single-precision softmax outputs in double precision, summing to 1 again.
fn normalised(row: [f32; 3]) -> [f64; 3] {
    normalised_sum(row.map(f64::from))
}

fn normalised_sum(row: [f64; 3]) -> [f64; 3] {
    let total: f64 = row.iter().sum();
    row.map(|p| p / total)
}

#[cfg(test)]
pub(crate) mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::mapping::config::HyperParams;
    use crate::mapping::model::init_varmap;

    /// The paper's network with seeded random weights: untrained, but its outputs
    /// depend on the window, which is all these tests need.
    pub(crate) fn untrained_net(seed: u64) -> ReactionNet {
        let hp = HyperParams::paper();
        let varmap = init_varmap(&hp, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
        ReactionNet::from_varmap(&hp, &varmap).unwrap()
    }

    pub(crate) fn frame(index: u64, timestamp: f64, smile: f64) -> Frame {
        Frame {
            frame: index,
            timestamp,
            face_id: 0,
            confidence: 0.98,
            success: true,
            au_c: [smile.min(1.0); crate::reactions::openface::AU_C.len()],
            au_r: [smile; crate::reactions::openface::AU_R.len()],
            pose: [0.0, 0.0, 500.0, 0.1 * smile, 0.0, 0.0],
        }
    }

    #[test]
    fn a_pickup_waits_for_its_windows_look_ahead() {
        let net = untrained_net(1);
        let after = net.window().after;
        let mut learner = Learner::new(net, Stride::new(1).unwrap(), UpdateRule::BAYES).unwrap();
        // Frames every 0.1 s from 0.1; the pickup at 10.45 on the session clock, 10 s
        // after OpenFace started, falls in the frame at 0.5.
        learner.pickup(3, ObjectKind::Passenger, 10.45);
        learner.push_frame(&frame(1, 0.1, 0.0)).unwrap();
        assert_eq!(learner.waiting(), 1, "no offset, no placing");
        learner.set_clock_offset(10.0);
        let mut updated_at = None;
        for i in 2..=40_u64 {
            let updates = learner.push_frame(&frame(i, i as f64 / 10.0, (i % 3) as f64)).unwrap();
            if let Some(update) = updates.first() {
                updated_at = Some(i);
                assert_eq!(update.step, 3);
                assert_eq!(update.anchor_frame, 5);
                assert!((update.probabilities.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
        }
        // The anchor is frame 5; the window is complete with frame 5 + l.
        assert_eq!(updated_at, Some(5 + after as u64));
        assert_eq!(learner.belief().events(), 1);
        assert_eq!(learner.waiting(), 0);
        assert!(learner.belief().entropy() < 6_f64.ln());
    }

    #[test]
    fn pickups_before_the_first_frame_are_counted_not_used() {
        let mut learner =
            Learner::new(untrained_net(2), Stride::new(1).unwrap(), UpdateRule::BAYES).unwrap();
        learner.set_clock_offset(0.0);
        learner.pickup(1, ObjectKind::Roadblock, 0.0);
        for i in 1..=20_u64 {
            learner.push_frame(&frame(i, 0.5 + i as f64 / 10.0, 0.0)).unwrap();
        }
        assert_eq!(learner.unplaced(), 1);
        assert_eq!(learner.belief().events(), 0);
    }

    #[test]
    fn the_authors_learner_reads_the_mean_of_the_detectors_newest_outputs() {
        let mut learner = Learner::authors(untrained_net(8), Stride::new(1).unwrap()).unwrap();
        let after = learner.window().after as u64;
        learner.set_clock_offset(10.0);
        // Read at 10 + 3.05 s on the session clock: frame 30 (3.0 s) is the newest then.
        learner.pickup(4, ObjectKind::Roadblock, 13.05);
        let mut updates = Vec::new();
        for i in 1..=30_u64 {
            updates.extend(learner.push_frame(&frame(i, i as f64 / 10.0, (i % 4) as f64)).unwrap());
        }
        assert!(updates.is_empty(), "nothing later than the reading time yet");
        updates.extend(learner.push_frame(&frame(31, 3.1, 0.0)).unwrap());
        let [update] = updates[..] else { panic!("one update, got {updates:?}") };
        // The 4 outputs are those of the windows ending at frames 27..=30.
        let anchors = (26 - after as usize)..(30 - after as usize);
        let mut mean = [0.0; 3];
        for anchor in anchors {
            for (sum, p) in mean.iter_mut().zip(learner.classify(anchor).unwrap()) {
                *sum += p / 4.0;
            }
        }
        for (got, want) in update.probabilities.iter().zip(mean) {
            assert!((got - want).abs() < 1e-12, "{:?} vs {mean:?}", update.probabilities);
        }
        assert_eq!(update.anchor_frame, 30 - after);
        let mut expected = Belief::uniform(UpdateRule::AuthorsOnline);
        expected.update(ObjectKind::Roadblock, update.probabilities).unwrap();
        assert_eq!(learner.belief(), &expected);
    }

    #[test]
    fn the_update_is_the_belief_rule_on_the_windows_probabilities() {
        let mut learner =
            Learner::new(untrained_net(3), Stride::new(1).unwrap(), UpdateRule::BAYES).unwrap();
        learner.set_clock_offset(0.0);
        learner.pickup(2, ObjectKind::ParkedCar, 0.2);
        let mut updates = Vec::new();
        for i in 1..=30_u64 {
            updates.extend(learner.push_frame(&frame(i, i as f64 / 10.0, 1.5)).unwrap());
        }
        let [update] = updates[..] else { panic!("one update, got {updates:?}") };
        let mut expected = Belief::uniform(UpdateRule::BAYES);
        expected.update(ObjectKind::ParkedCar, update.probabilities).unwrap();
        assert_eq!(learner.belief(), &expected);
    }
}
