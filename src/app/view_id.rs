//! Which views the application has: their order, names, keys and panels. Imports
//! nothing, so that actions, key tables and views can all name a view.

/// The application's views, in the order of their keys (`1` is the first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ViewId {
    /// A masked replay whose colours a proxy ranks (Sec. 5's human proxy test).
    Proxy,
    /// A recorded session: both playbacks, the reactions, the mapping and the belief.
    Observe,
    /// A recorded Robotaxi episode played back.
    Replay,
    /// A robot sorting trajectory played back.
    Sorting,
    /// The person drives Robotaxi with the arrow keys.
    Practice,
    /// A reaction mapping trained in the background, its curves as they come.
    Train,
    /// The paper's experiments on a trained run.
    Evaluate,
    /// Gestures and sentiments marked on a session's reaction stream.
    Annotate,
    /// The belief-driven agent learning online from reactions as they stream in.
    Live,
}

impl ViewId {
    pub const ALL: [Self; 9] = [
        Self::Observe,
        Self::Replay,
        Self::Sorting,
        Self::Practice,
        Self::Train,
        Self::Evaluate,
        Self::Proxy,
        Self::Annotate,
        Self::Live,
    ];

    /// The name in the tab bar and the help.
    pub fn title(self) -> &'static str {
        match self {
            Self::Observe => "Observe",
            Self::Replay => "Replay",
            Self::Proxy => "Proxy test",
            Self::Sorting => "Robot sorting",
            Self::Practice => "Practice",
            Self::Train => "Train",
            Self::Evaluate => "Evaluate",
            Self::Annotate => "Annotate",
            Self::Live => "Live",
        }
    }

    /// The view's place in [`Self::ALL`].
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|&v| v == self).unwrap_or_default()
    }

    /// The view's panels, named as the help says which has the focus, in the order Tab
    /// moves the focus through them.
    pub fn panels(self) -> &'static [&'static str] {
        match self {
            Self::Observe => &[
                "Robotaxi",
                "Robot sorting",
                "AU intensity",
                "Nod / shake energy",
                "Mapping",
                "Posterior",
                "Head-motion spectrum",
                "Tracking confidence",
                "Belief entropy",
            ],
            Self::Replay => &[
                "Playback",
                "Events",
                "AU intensity",
                "Nod / shake energy",
                "Mapping",
                "Posterior",
                "Head-motion spectrum",
                "Tracking confidence",
                "Belief entropy",
            ],
            Self::Sorting => &["From above", "From the side", "Figures"],
            Self::Practice => &["Robotaxi", "Episode", "Legend"],
            Self::Train => &["Loss", "Run", "Trials"],
            Self::Evaluate => {
                &["H1 · tau per subject", "H1 · tau against events", "Priors", "H3", "H2"]
            }
            Self::Proxy => &[
                "Proxy test",
                "Your ranking",
                "AU intensity",
                "Nod / shake energy",
                "Tracking confidence",
            ],
            Self::Annotate => {
                &["Annotate", "Marks", "AU intensity", "Nod / shake energy", "Tracking confidence"]
            }
            Self::Live => &[
                "Live",
                "Posterior",
                "Mapping",
                "AU intensity",
                "Nod / shake energy",
                "Belief entropy",
            ],
        }
    }

    /// The capital letter that shows the view, as its digit does (capitals, because the
    /// views' own keys are small letters; `?` lists them).
    pub const fn letter(self) -> char {
        match self {
            Self::Observe => 'O',
            Self::Replay => 'R',
            Self::Sorting => 'S',
            Self::Practice => 'P',
            Self::Train => 'T',
            Self::Evaluate => 'E',
            Self::Proxy => 'X',
            Self::Annotate => 'A',
            Self::Live => 'L',
        }
    }

    /// The view's name on the command line (`render --view NAME`).
    pub fn slug(self) -> &'static str {
        match self {
            Self::Observe => "observe",
            Self::Replay => "replay",
            Self::Proxy => "proxy",
            Self::Sorting => "sorting",
            Self::Practice => "practice",
            Self::Train => "train",
            Self::Evaluate => "evaluate",
            Self::Annotate => "annotate",
            Self::Live => "live",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_view_has_panels_with_distinct_names() {
        for view in ViewId::ALL {
            let panels = view.panels();
            assert!(!panels.is_empty(), "{view:?}");
            for (i, panel) in panels.iter().enumerate() {
                assert!(!panels[i + 1..].contains(panel), "{view:?} names {panel} twice");
            }
        }
    }

    #[test]
    fn views_have_distinct_names() {
        for (i, a) in ViewId::ALL.iter().enumerate() {
            for b in &ViewId::ALL[i + 1..] {
                assert_ne!(a.title(), b.title());
                assert_ne!(a.slug(), b.slug());
                assert_ne!(a.letter(), b.letter());
            }
        }
    }
}
