//! What OpenFace would measure of a face: gestures as AU and head-pose time courses,
//! plus resting intensities, correlated noise, blinks, head drift and tracking losses.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, StandardNormal};

use super::Gesture;
use super::person::Person;
use crate::reactions::openface::Frame;

/// `AU_r` units at apex for a gesture of amplitude 1 on an AU of weight 1.
const APEX_INTENSITY: f64 = 2.5;
/// Head rotation (radians) at apex for a nod or shake of amplitude 1.
const HEAD_SWING_RAD: f64 = 0.08;
/// Upward head tilt (radians) of an eye roll of amplitude 1.
const ROLL_TILT_RAD: f64 = 0.05;
/// Frame-to-frame correlation of the intensity noise at 30 Hz.
const NOISE_CORRELATION: f64 = 0.8;
/// Head-pose jitter per frame: mm, then radians.
const TREMOR_MM: f64 = 0.4;
const TREMOR_RAD: f64 = 0.003;

/// Places in the `AU_r` order ([`openface::AU_R`](crate::reactions::openface::AU_R)).
mod au {
    use crate::reactions::openface::{au_c, au_r};

    pub const AU01: usize = au_r("AU01");
    pub const AU02: usize = au_r("AU02");
    pub const AU04: usize = au_r("AU04");
    pub const AU05: usize = au_r("AU05");
    pub const AU06: usize = au_r("AU06");
    pub const AU07: usize = au_r("AU07");
    pub const AU09: usize = au_r("AU09");
    pub const AU10: usize = au_r("AU10");
    pub const AU12: usize = au_r("AU12");
    pub const AU14: usize = au_r("AU14");
    pub const AU15: usize = au_r("AU15");
    pub const AU17: usize = au_r("AU17");
    pub const AU23: usize = au_r("AU23");
    pub const AU25: usize = au_r("AU25");
    pub const AU26: usize = au_r("AU26");
    pub const AU45: usize = au_r("AU45");
    /// Places in the `AU_c` order: lip suck (no intensity column) and blink.
    pub const AU28_C: usize = au_c("AU28");
    pub const AU45_C: usize = au_c("AU45");
}

/// The action units a gesture moves, with their share of its intensity (FACS: smiles
/// are AU06 + AU12, frowns AU04, raised brows AU01 + AU02, pouts AU17 + AU23 + AU15).
fn action_units(gesture: Gesture) -> &'static [(usize, f64)] {
    match gesture {
        Gesture::Smile => &[(au::AU06, 0.7), (au::AU12, 1.0), (au::AU25, 0.35), (au::AU10, 0.2)],
        Gesture::Pout => &[(au::AU17, 0.9), (au::AU23, 0.6), (au::AU15, 0.5)],
        Gesture::EyebrowRaise => {
            &[(au::AU01, 0.9), (au::AU02, 0.8), (au::AU05, 0.4), (au::AU26, 0.2)]
        }
        Gesture::EyebrowFrown => &[(au::AU04, 1.0), (au::AU07, 0.5), (au::AU09, 0.15)],
        Gesture::EyeRoll => &[(au::AU01, 0.35), (au::AU05, 0.3), (au::AU14, 0.4)],
        Gesture::HeadNod | Gesture::HeadShake => &[],
    }
}

/// One gesture performed: its time course is an onset, an apex and an offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Performance {
    pub gesture: Gesture,
    pub onset_s: f64,
    pub duration_s: f64,
    pub amplitude: f64,
    /// Oscillation frequency of nods and shakes (2-3 Hz).
    pub frequency_hz: f64,
}

impl Performance {
    pub fn end_s(&self) -> f64 {
        self.onset_s + self.duration_s
    }

    fn envelope(&self, t: f64) -> f64 {
        envelope(self.onset_s, self.duration_s, t)
    }

    /// Peak `AU_r` intensity this gesture adds (how visible it is to an annotator).
    pub fn apex_intensity(&self) -> f64 {
        self.amplitude * APEX_INTENSITY
    }
}

/// 0 outside `[onset, onset + duration]`, rising over the first 30 %, held to 60 %,
/// falling back to 0.
fn envelope(onset_s: f64, duration_s: f64, t: f64) -> f64 {
    let u = (t - onset_s) / duration_s;
    let quarter = std::f64::consts::FRAC_PI_2;
    if !(0.0..=1.0).contains(&u) {
        0.0
    } else if u < 0.3 {
        (quarter * u / 0.3).sin().powi(2)
    } else if u < 0.6 {
        1.0
    } else {
        (quarter * (u - 0.6) / 0.4).cos().powi(2)
    }
}

/// One blink (AU45).
#[derive(Debug, Clone, Copy)]
struct Blink {
    onset_s: f64,
    duration_s: f64,
    amplitude: f64,
}

/// The measured face over time: everything but the gestures' scheduling.
pub(super) struct Face {
    noise: [f64; crate::reactions::openface::AU_R.len()],
    drift: [f64; 6],
    blink: Option<Blink>,
    next_blink_s: f64,
    dropout_until_s: f64,
    next_dropout_s: f64,
}

impl Face {
    pub fn new(person: &Person, rng: &mut ChaCha8Rng) -> Self {
        let mut face = Self {
            noise: [0.0; crate::reactions::openface::AU_R.len()],
            drift: [0.0; 6],
            blink: None,
            next_blink_s: 0.0,
            dropout_until_s: f64::NEG_INFINITY,
            next_dropout_s: 0.0,
        };
        face.next_blink_s = waiting_time(rng, person.blinks_per_min);
        face.next_dropout_s = waiting_time(rng, person.dropouts_per_min);
        face
    }

    /// The frame OpenFace would write at time `t` while `gestures` are under way.
    pub fn frame(
        &mut self,
        person: &Person,
        rng: &mut ChaCha8Rng,
        number: u64,
        t: f64,
        dt: f64,
        gestures: &[Performance],
    ) -> Frame {
        self.advance_blinks(person, rng, t);
        self.advance_drift(person, rng, dt);
        if t >= self.next_dropout_s {
            let length = Exp::new(1.0 / person.dropout_mean_s.max(0.05))
                .map_or(person.dropout_mean_s, |d| d.sample(rng));
            self.dropout_until_s = t + length.clamp(0.1, 3.0);
            self.next_dropout_s = self.dropout_until_s + waiting_time(rng, person.dropouts_per_min);
        }
        let mut frame = self.measure(person, rng, t, gestures);
        frame.frame = number;
        frame.timestamp = t;
        if t < self.dropout_until_s {
            lose_track(&mut frame, rng);
        }
        frame
    }

    fn measure(
        &mut self,
        person: &Person,
        rng: &mut ChaCha8Rng,
        t: f64,
        gestures: &[Performance],
    ) -> Frame {
        let mut intensity = person.au_rest;
        let mut pose = person.pose_offset;
        for (p, d) in pose.iter_mut().zip(&self.drift) {
            *p += d;
        }
        let mut lip_suck = 0.0;
        for gesture in gestures {
            let envelope = gesture.envelope(t);
            if envelope == 0.0 {
                continue;
            }
            let level = gesture.amplitude * envelope;
            for &(index, share) in action_units(gesture.gesture) {
                intensity[index] += APEX_INTENSITY * share * level;
            }
            let swing =
                (std::f64::consts::TAU * gesture.frequency_hz * (t - gesture.onset_s)).sin();
            match gesture.gesture {
                Gesture::HeadNod => pose[3] += HEAD_SWING_RAD * level * swing,
                Gesture::HeadShake => pose[4] += HEAD_SWING_RAD * 1.2 * level * swing,
                Gesture::EyeRoll => pose[3] -= ROLL_TILT_RAD * level,
                Gesture::Pout => lip_suck += APEX_INTENSITY * 0.5 * level,
                _ => {}
            }
        }
        if let Some(blink) = &self.blink {
            intensity[au::AU45] +=
                APEX_INTENSITY * blink.amplitude * envelope(blink.onset_s, blink.duration_s, t);
        }
        let innovation = (1.0 - NOISE_CORRELATION * NOISE_CORRELATION).sqrt() * person.au_noise;
        let mut au_r = [0.0; crate::reactions::openface::AU_R.len()];
        for ((r, noise), clean) in au_r.iter_mut().zip(&mut self.noise).zip(intensity) {
            *noise = NOISE_CORRELATION * *noise + innovation * normal(rng);
            *r = (clean + *noise).clamp(0.0, 5.0);
        }
        let mut au_c = [0.0; crate::reactions::openface::AU_C.len()];
        for (j, c) in au_c.iter_mut().enumerate() {
            let level = match j {
                au::AU28_C => lip_suck,
                au::AU45_C => au_r[au::AU45],
                _ => au_r[j],
            };
            *c = if level + person.presence_noise * normal(rng) >= 1.0 { 1.0 } else { 0.0 };
        }
        for (i, p) in pose.iter_mut().enumerate() {
            *p += normal(rng) * if i < 3 { TREMOR_MM } else { TREMOR_RAD };
        }
        Frame {
            frame: 0,
            face_id: 0,
            timestamp: t,
            confidence: (0.93 + 0.02 * normal(rng)).clamp(0.8, 0.98),
            success: true,
            au_c,
            au_r,
            pose,
        }
    }

    fn advance_blinks(&mut self, person: &Person, rng: &mut ChaCha8Rng, t: f64) {
        if self.blink.is_some_and(|b| b.onset_s + b.duration_s < t) {
            self.blink = None;
        }
        if t >= self.next_blink_s {
            self.blink = Some(Blink {
                onset_s: self.next_blink_s,
                duration_s: rng.random_range(0.1..0.25),
                amplitude: rng.random_range(0.6..1.2),
            });
            self.next_blink_s += waiting_time(rng, person.blinks_per_min).max(0.3);
        }
    }

    /// Slow head drift: an Ornstein-Uhlenbeck process per pose component.
    fn advance_drift(&mut self, person: &Person, rng: &mut ChaCha8Rng, dt: f64) {
        let decay = (-dt / person.drift_time_s.max(0.1)).exp();
        let spread = (1.0 - decay * decay).sqrt();
        for (i, d) in self.drift.iter_mut().enumerate() {
            let sd = if i < 3 { person.drift_mm } else { person.drift_rad };
            *d = decay * *d + spread * sd * normal(rng);
        }
    }
}

/// What OpenFace writes when it loses the face: success 0, low confidence, no AUs and
/// absurd pose values.
fn lose_track(frame: &mut Frame, rng: &mut ChaCha8Rng) {
    frame.success = false;
    frame.confidence = rng.random_range(0.0..0.25);
    frame.au_c = [0.0; crate::reactions::openface::AU_C.len()];
    frame.au_r = [0.0; crate::reactions::openface::AU_R.len()];
    for (i, p) in frame.pose.iter_mut().enumerate() {
        *p = if i < 3 {
            rng.random_range(-3000.0..3000.0)
        } else {
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
        };
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Seconds to the next event of a Poisson process with `per_min` events per minute
/// (never, for a zero rate).
pub(super) fn waiting_time(rng: &mut ChaCha8Rng, per_min: f64) -> f64 {
    match Exp::new(per_min / 60.0) {
        Ok(exp) if per_min > 0.0 => exp.sample(rng),
        _ => f64::INFINITY,
    }
}
