//! Arguments and value parsers that several commands take.

use anyhow::Result;
use clap::{Args, ValueEnum};
use serde::Serialize;

use crate::ui::theme::{ColorMode, Theme};

/// How a command that draws looks (the application, its views, a frame printed as text).
#[derive(Debug, Args)]
pub struct ThemeArgs {
    /// A built-in theme name or a theme .toml file (over the default theme).
    #[arg(long, value_name = "NAME|FILE", display_order = 1000)]
    theme: Option<String>,
}

impl ThemeArgs {
    pub(super) fn load(&self) -> Result<Theme> {
        let mode = ColorMode::from_env(
            std::env::var("NO_COLOR").ok().as_deref(),
            std::env::var("COLORTERM").ok().as_deref(),
        );
        Ok(Theme::load(self.theme.as_deref(), mode)?)
    }
}

/// How a command that opens a terminal view looks, and whether it takes the mouse; only
/// such commands take these, after the command's name (`empathic record --theme light`).
#[derive(Debug, Args)]
pub struct ViewArgs {
    #[command(flatten)]
    pub(super) theme: ThemeArgs,
    /// Take the mouse in the terminal views: a click on the tab bar switches views, the
    /// wheel moves the cursor (off by default, so the terminal's own selection works).
    #[arg(long, display_order = 1001)]
    pub(super) mouse: bool,
}

/// The size of a frame printed as text, for every command that prints one: the
/// application's minimum.
pub(super) const PRINTED_FRAME_SIZE: &str = "80x24";

/// Parses `80x24`.
pub(super) fn parse_size(text: &str) -> Result<(u16, u16), String> {
    let (w, h) =
        text.split_once('x').ok_or_else(|| format!("{text:?} is not WIDTHxHEIGHT, e.g. 80x24"))?;
    let number = |s: &str| {
        s.parse::<u16>().map_err(|_| {
            format!("{s:?} in {text:?} is not a size: WIDTHxHEIGHT in whole cells, e.g. 80x24")
        })
    };
    Ok((number(w)?, number(h)?))
}

pub(super) fn parse_pace(text: &str) -> Result<f64, String> {
    text.parse::<f64>()
        .ok()
        .filter(|p| p.is_finite() && (0.05..=50.0).contains(p))
        .ok_or_else(|| format!("{text:?} is not a pace between 0.05 and 50 steps per second"))
}

/// Which agent drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AgentChoice {
    /// The study agent: three pseudo-optimal policies, switching with p = 0.1.
    Mixed,
    /// Always go for passengers.
    Passenger,
    /// Always go for roadblocks.
    Roadblock,
    /// Always go for parked cars.
    ParkedCar,
    /// A uniformly random action each step.
    Random,
}
