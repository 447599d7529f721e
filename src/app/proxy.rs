//! The proxy test's state (Sec. 5): a person watches a semantically masked replay of a
//! session (each object type an anonymous colour, fixed for the test; no reward, return
//! or object name shown) beside the observer's recorded reaction stream, and ranks the
//! three colours; the answer is scored by Kendall's tau against the truth and stored.

use std::path::PathBuf;

use super::action::Action;
use super::episode::EpisodeSnapshot;
use super::keymap::{Binding, PROXY_NAME, PROXY_RANK, PROXY_UNNAMED, REPLAY};
use super::observe::{PanelsSnapshot, ReactionPanels};
use super::robotaxi_playback::RobotaxiPlayback;
use super::view::{Outcome, View};
use super::work::Effect;
use crate::experiments::{Masking, answer_tau};
use crate::reactions::features::Stride;
use crate::session::format::{MaskColour, ProxyAnswer};
use crate::session::name::check;
use crate::session::{Session, SessionError};

/// Why the proxy test shows no mapping: it would name the rewards.
const HIDDEN: &str = "hidden in the proxy test";

/// Where the test is.
#[derive(Debug, Clone, PartialEq)]
pub enum Stage {
    /// No id yet and the prompt closed (as the test opens, or after Esc): the keys
    /// switch views and quit; Enter opens the prompt.
    Unnamed,
    /// The prompt is open: the person types their proxy id.
    Naming,
    /// Watching and ranking.
    Ranking,
    /// The answer went to the runtime to be stored.
    Saving,
    /// Stored (`Ok` names the file) or not (`Err` says why; the answer is on screen).
    Done(Result<String, String>),
}

/// A proxy test of one session.
#[derive(Debug)]
pub struct ProxyTest {
    replay: RobotaxiPlayback,
    times: Vec<f64>,
    panels: ReactionPanels,
    masking: Masking,
    /// The session folder answers are appended to; `None` scores without storing.
    save_to: Option<PathBuf>,
    proxy: String,
    stage: Stage,
    /// Colours ranked so far, the most rewarding first.
    ranked: Vec<MaskColour>,
    /// The answer entered and its tau against the truth.
    answer: Option<(ProxyAnswer, f64)>,
    /// A problem with what was typed, shown until the next key.
    problem: Option<String>,
    effects: Vec<Effect>,
}

impl ProxyTest {
    /// The test of `session` under `masking`, as `proxy` (when `None`, Enter opens a
    /// prompt for it, so that the keys stay keys until then); answers are appended to the session's `proxy.jsonl` when `store` holds.
    pub fn new(
        session: &Session,
        masking: Masking,
        proxy: Option<String>,
        store: bool,
        stride: Stride,
    ) -> Result<Self, SessionError> {
        let stage = if proxy.is_some() { Stage::Ranking } else { Stage::Unnamed };
        Ok(Self {
            replay: RobotaxiPlayback::new(String::new(), session.recording()),
            times: session.step_times(),
            panels: ReactionPanels::of(session, None, HIDDEN, stride)?,
            masking,
            save_to: store.then(|| session.dir.clone()),
            proxy: proxy.unwrap_or_default(),
            stage,
            ranked: Vec::new(),
            answer: None,
            problem: None,
            effects: Vec::new(),
        })
    }

    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    pub fn proxy(&self) -> &str {
        &self.proxy
    }

    pub fn masking(&self) -> Masking {
        self.masking
    }

    pub fn ranked(&self) -> &[MaskColour] {
        &self.ranked
    }

    pub fn answer(&self) -> Option<&(ProxyAnswer, f64)> {
        self.answer.as_ref()
    }

    pub fn problem(&self) -> Option<&str> {
        self.problem.as_deref()
    }

    /// Whether answers are stored (else only scored).
    pub fn stores(&self) -> bool {
        self.save_to.is_some()
    }

    /// The episode on screen; the view shows its field only.
    pub fn episode(&self) -> EpisodeSnapshot<'_> {
        self.replay.snapshot()
    }

    /// The reaction panels at the step on screen.
    pub fn panels(&self) -> PanelsSnapshot<'_> {
        let time = self.times.get(self.replay.position().0).copied().unwrap_or_default();
        self.panels.at(time)
    }

    /// The runtime stored the answer, or could not.
    pub fn saved(&mut self, outcome: Result<String, String>) {
        if self.stage == Stage::Saving {
            self.stage = Stage::Done(outcome);
        }
    }

    fn name(&mut self, action: Action) -> Outcome {
        match action {
            Action::Type(c) => self.proxy.push(c),
            Action::Erase => {
                self.proxy.pop();
            }
            Action::Confirm => match check("proxy id", &self.proxy) {
                Ok(()) => self.stage = Stage::Ranking,
                Err(error) => self.problem = Some(error.to_string()),
            },
            Action::Decline => self.stage = Stage::Unnamed,
            _ => return Outcome::Ignored,
        }
        Outcome::Used
    }

    fn open_the_prompt(&mut self, action: Action) -> Outcome {
        if action != Action::Confirm {
            return Outcome::Ignored;
        }
        self.stage = Stage::Naming;
        Outcome::Used
    }

    fn rank(&mut self, action: Action) -> Outcome {
        match action {
            Action::Rank(colour) if !self.ranked.contains(&colour) => self.ranked.push(colour),
            Action::Rank(_) => {}
            Action::Erase => {
                self.ranked.pop();
            }
            Action::Confirm => self.submit(),
            _ => return self.replay.update(action),
        }
        Outcome::Used
    }

    fn submit(&mut self) {
        let Ok(ranked) = <[MaskColour; 3]>::try_from(self.ranked.as_slice()) else {
            self.problem = Some("rank all three colours first".to_owned());
            return;
        };
        let answer = self.masking.answer(&self.proxy, ranked);
        let tau = answer_tau(&answer);
        self.stage = match &self.save_to {
            Some(dir) => {
                self.effects
                    .push(Effect::SaveProxyAnswer { dir: dir.clone(), answer: answer.clone() });
                Stage::Saving
            }
            None => Stage::Done(Err("not stored: open a session to store answers".to_owned())),
        };
        self.answer = Some((answer, tau));
    }
}

impl View for ProxyTest {
    fn keys(&self) -> Vec<Binding> {
        match self.stage {
            Stage::Naming => PROXY_NAME.to_vec(),
            Stage::Unnamed => PROXY_UNNAMED.to_vec(),
            Stage::Ranking => {
                let mut keys: Vec<Binding> = REPLAY.to_vec();
                keys.extend(PROXY_RANK.iter().map(|&binding| {
                    let enabled = match binding.action {
                        Action::Rank(colour) => !self.ranked.contains(&colour),
                        Action::Erase => !self.ranked.is_empty(),
                        _ => self.ranked.len() == MaskColour::ALL.len(),
                    };
                    binding.when(enabled)
                }));
                keys
            }
            Stage::Saving | Stage::Done(_) => REPLAY.to_vec(),
        }
    }

    fn update(&mut self, action: Action) -> Outcome {
        if !matches!(action, Action::Tick(_)) {
            self.problem = None;
        }
        match self.stage {
            Stage::Naming => self.name(action),
            Stage::Unnamed => self.open_the_prompt(action),
            Stage::Ranking => self.rank(action),
            Stage::Saving | Stage::Done(_) => self.replay.update(action),
        }
    }

    fn animating(&self) -> bool {
        self.replay.is_playing()
    }

    fn accepts_text(&self) -> bool {
        self.stage == Stage::Naming
    }

    fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::robotaxi::ObjectKind;

    fn test(proxy: Option<&str>, store: bool) -> ProxyTest {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("sessions/sim-00-mixed-seed2020");
        let session = Session::open(&dir).unwrap();
        ProxyTest::new(
            &session,
            Masking::seeded(4),
            proxy.map(str::to_owned),
            store,
            Stride::DEFAULT,
        )
        .unwrap()
    }

    fn enabled(test: &ProxyTest, action: Action) -> bool {
        test.keys().iter().any(|b| b.action == action && b.enabled)
    }

    #[test]
    fn the_keys_stay_keys_until_enter_opens_the_id_prompt() {
        let mut test = test(None, false);
        assert_eq!(*test.stage(), Stage::Unnamed);
        assert!(!test.accepts_text(), "digits switch views, `q` quits");
        for action in [Action::Quit, Action::Type('8'), Action::ToggleHelp] {
            assert_eq!(test.update(action), Outcome::Ignored, "{action:?}");
        }
        assert!(enabled(&test, Action::Confirm));
        assert_eq!(test.update(Action::Confirm), Outcome::Used);
        assert_eq!(*test.stage(), Stage::Naming);
        assert!(test.accepts_text() && test.proxy().is_empty());
    }

    #[test]
    fn the_id_is_typed_and_checked_first() {
        let mut test = test(None, false);
        test.update(Action::Confirm);
        assert!(test.accepts_text());
        for c in "../x".chars() {
            test.update(Action::Type(c));
        }
        test.update(Action::Confirm);
        assert_eq!(*test.stage(), Stage::Naming);
        assert!(test.problem().is_some_and(|p| p.contains("..")), "{:?}", test.problem());
        for _ in 0..4 {
            test.update(Action::Erase);
        }
        "p01".chars().for_each(|c| {
            test.update(Action::Type(c));
        });
        test.update(Action::Confirm);
        assert_eq!(*test.stage(), Stage::Ranking);
        assert!(!test.accepts_text() && test.proxy() == "p01");
    }

    #[test]
    fn esc_leaves_the_prompt_keeping_what_was_typed_and_enter_takes_it_up() {
        let mut test = test(None, false);
        test.update(Action::Confirm);
        test.update(Action::Type('a'));
        assert_eq!(test.update(Action::Decline), Outcome::Used);
        assert_eq!(*test.stage(), Stage::Unnamed);
        assert!(!test.accepts_text());
        assert_eq!(test.update(Action::Quit), Outcome::Ignored, "q leaves the application");
        test.update(Action::Confirm);
        assert!(test.accepts_text() && test.proxy() == "a");
    }

    #[test]
    fn a_colour_is_ranked_once_and_submitting_needs_all_three() {
        let mut test = test(Some("ann"), true);
        test.update(Action::Rank(MaskColour::Orange));
        assert!(!enabled(&test, Action::Rank(MaskColour::Orange)));
        test.update(Action::Rank(MaskColour::Orange));
        assert_eq!(test.ranked(), [MaskColour::Orange]);
        assert!(!enabled(&test, Action::Confirm));
        test.update(Action::Confirm);
        assert_eq!(*test.stage(), Stage::Ranking);
        assert!(test.take_effects().is_empty());
        test.update(Action::Erase);
        let masking = test.masking();
        for kind in [ObjectKind::ParkedCar, ObjectKind::Passenger, ObjectKind::Roadblock] {
            test.update(Action::Rank(masking.colour(kind)));
        }
        test.update(Action::Confirm);
        assert_eq!(*test.stage(), Stage::Saving);
        let effects = test.take_effects();
        let [Effect::SaveProxyAnswer { answer, .. }] = effects.as_slice() else {
            panic!("{effects:?}");
        };
        assert_eq!(
            answer.ranking,
            [ObjectKind::ParkedCar, ObjectKind::Passenger, ObjectKind::Roadblock]
        );
        let (_, tau) = test.answer().unwrap();
        assert!((tau - answer_tau(answer)).abs() < 1e-12);
        test.saved(Err("disk full".to_owned()));
        assert_eq!(*test.stage(), Stage::Done(Err("disk full".to_owned())));
    }

    #[test]
    fn without_a_session_to_store_in_the_answer_is_scored_only() {
        let mut test = test(Some("ann"), false);
        for colour in MaskColour::ALL {
            test.update(Action::Rank(colour));
        }
        test.update(Action::Confirm);
        assert!(test.take_effects().is_empty());
        assert!(matches!(test.stage(), Stage::Done(Err(_))) && test.answer().is_some());
    }
}
