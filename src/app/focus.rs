//! Which panel of a view has the focus (Tab and Shift-Tab move it), and whether it is
//! zoomed to the whole view.

/// The focus over one view's panels ([`super::view_id::ViewId::panels`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Focus {
    /// The focused panel's place in the view's panel list.
    pub panel: usize,
    /// Whether the focused panel is drawn alone over the whole view.
    pub zoomed: bool,
}

impl Focus {
    /// The focus on the panel after this one of `panels`, the last wrapping round.
    pub fn next(self, panels: usize) -> Self {
        Self { panel: (self.panel + 1) % panels.max(1), ..self }
    }

    /// The focus on the panel before this one of `panels`, the first wrapping round.
    pub fn previous(self, panels: usize) -> Self {
        let panels = panels.max(1);
        Self { panel: (self.panel + panels - 1) % panels, ..self }
    }

    /// The same panel, zoomed if it was not and back if it was.
    pub fn zoom_toggled(self) -> Self {
        Self { zoomed: !self.zoomed, ..self }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tab_goes_round_the_panels_both_ways() {
        let mut focus = Focus::default();
        let visited: Vec<usize> = (0..4)
            .map(|_| {
                focus = focus.next(3);
                focus.panel
            })
            .collect();
        assert_eq!(visited, [1, 2, 0, 1]);
        assert_eq!(Focus::default().previous(3).panel, 2, "the first wraps to the last");
        assert_eq!(focus.previous(3).next(3), focus);
    }

    #[test]
    fn zoom_stays_on_the_panels_tab_reaches() {
        let zoomed = Focus::default().zoom_toggled();
        assert!(zoomed.zoomed);
        assert_eq!(zoomed.next(3), Focus { panel: 1, zoomed: true });
        assert_eq!(zoomed.zoom_toggled(), Focus::default());
    }

    #[test]
    fn a_view_of_one_panel_keeps_its_focus() {
        assert_eq!(Focus::default().next(1), Focus::default());
        assert_eq!(Focus::default().previous(1), Focus::default());
        assert_eq!(Focus::default().next(0), Focus::default());
    }
}
