//! What every view does with help and quit: `?` toggles the help, and `q`/Esc closes
//! the help before it quits.

use super::action::Action;

/// The help and quit state every view has.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Controls {
    help: bool,
    quit: bool,
}

impl Controls {
    /// Handles help and quit; returns whether the action was one of them.
    pub fn apply(&mut self, action: Action) -> bool {
        match action {
            Action::Quit if self.help => self.help = false,
            Action::Quit => self.quit = true,
            Action::ToggleHelp => self.help = !self.help,
            _ => return false,
        }
        true
    }

    pub fn help_shown(self) -> bool {
        self.help
    }

    pub fn should_quit(self) -> bool {
        self.quit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quit_closes_the_help_first() {
        let mut controls = Controls::default();
        assert!(controls.apply(Action::ToggleHelp));
        assert!(controls.apply(Action::Quit));
        assert!(!controls.help_shown() && !controls.should_quit());
        controls.apply(Action::Quit);
        assert!(controls.should_quit());
        assert!(!controls.apply(Action::StepForward));
    }
}
