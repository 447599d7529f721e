//! Themes: styles by role, from TOML files in `themes/` (the default one embedded).
//!
//! A theme file sets any of the roles; what it leaves out comes from the default
//! theme. Unknown keys and bad colours are errors naming the key and value.

use std::path::Path;
use std::str::FromStr;

use ratatui::style::{Color, Modifier, Style};
use serde::Deserialize;

/// The themes shipped in the binary, by name.
pub const BUILT_IN: [(&str, &str); 5] = [
    ("dark", include_str!("../../themes/dark.toml")),
    ("light", include_str!("../../themes/light.toml")),
    ("high-contrast", include_str!("../../themes/high-contrast.toml")),
    ("colour-blind", include_str!("../../themes/colour-blind.toml")),
    ("16-colour", include_str!("../../themes/16-colour.toml")),
];

/// What colours the terminal can show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorMode {
    TrueColor,
    Indexed,
    /// `NO_COLOR` is set: modifiers only.
    None,
}

impl ColorMode {
    /// Reads `NO_COLOR` and `COLORTERM` as terminals and the no-color.org convention set them.
    pub fn from_env(no_color: Option<&str>, colorterm: Option<&str>) -> Self {
        if no_color.is_some_and(|v| !v.is_empty()) {
            Self::None
        } else if colorterm.is_some_and(|v| v == "truecolor" || v == "24bit") {
            Self::TrueColor
        } else {
            Self::Indexed
        }
    }
}

/// A theme file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ThemeError {
    #[error("no theme named {name:?}; built-in themes: {known}, or give a path to a .toml file")]
    Unknown { name: String, known: String },
    #[error("cannot read theme {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("theme {source_name}: {message}")]
    Invalid { source_name: String, message: String },
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStyle {
    fg: Option<String>,
    bg: Option<String>,
    bold: Option<bool>,
    dim: Option<bool>,
    italic: Option<bool>,
    underlined: Option<bool>,
    reversed: Option<bool>,
}

impl RawStyle {
    fn overlay(self, over: Self) -> Self {
        Self {
            fg: over.fg.or(self.fg),
            bg: over.bg.or(self.bg),
            bold: over.bold.or(self.bold),
            dim: over.dim.or(self.dim),
            italic: over.italic.or(self.italic),
            underlined: over.underlined.or(self.underlined),
            reversed: over.reversed.or(self.reversed),
        }
    }

    fn resolve(&self, role: &str, mode: ColorMode) -> Result<Style, String> {
        let color = |key: &str, value: &Option<String>| -> Result<Option<Color>, String> {
            value
                .as_deref()
                .map(|text| {
                    Color::from_str(text).map_err(|_| {
                        format!(
                            "roles.{role}.{key} = {text:?} is not a colour; use a name such as \
                             \"light_green\", \"#rrggbb\", or an index \"0\" to \"255\""
                        )
                    })
                })
                .transpose()
                .map(|c| c.and_then(|c| adapt(c, mode)))
        };
        let mut style = Style::default();
        if let Some(fg) = color("fg", &self.fg)? {
            style = style.fg(fg);
        }
        if let Some(bg) = color("bg", &self.bg)? {
            style = style.bg(bg);
        }
        let flags = [
            (self.bold, Modifier::BOLD),
            (self.dim, Modifier::DIM),
            (self.italic, Modifier::ITALIC),
            (self.underlined, Modifier::UNDERLINED),
            (self.reversed, Modifier::REVERSED),
        ];
        for (on, modifier) in flags {
            if on == Some(true) {
                style = style.add_modifier(modifier);
            }
        }
        Ok(style)
    }
}

/// Turns a colour into one the terminal can show, or none without colour.
fn adapt(color: Color, mode: ColorMode) -> Option<Color> {
    match (mode, color) {
        (ColorMode::None, _) => None,
        (ColorMode::Indexed, Color::Rgb(r, g, b)) => {
            Some(Color::Indexed(nearest_xterm_index(r, g, b)))
        }
        (_, c) => Some(c),
    }
}

/// The nearest colour of the xterm 6x6x6 cube (indices 16 to 231).
fn nearest_xterm_index(r: u8, g: u8, b: u8) -> u8 {
    let level = |c: u8| -> u8 {
        const STEPS: [u8; 6] = [0, 95, 135, 175, 215, 255];
        let nearest =
            STEPS.iter().enumerate().min_by_key(|(_, s)| s.abs_diff(c)).map_or(0, |(i, _)| i);
        nearest as u8
    };
    16 + 36 * level(r) + 6 * level(g) + level(b)
}

macro_rules! roles {
    ($($role:ident: $doc:literal),* $(,)?) => {
        #[derive(Debug, Clone, Default, Deserialize)]
        #[serde(deny_unknown_fields)]
        struct RawRoles {
            $($role: Option<RawStyle>,)*
        }

        impl RawRoles {
            fn overlay(self, over: Self) -> Self {
                Self { $($role: merge(self.$role, over.$role),)* }
            }
        }

        /// Styles by role; views pick a role, never a colour.
        #[derive(Debug, Clone, PartialEq, Eq)]
        pub struct Theme {
            pub name: String,
            $(#[doc = $doc] pub $role: Style,)*
        }

        impl Theme {
            fn from_raw(raw: RawTheme, mode: ColorMode) -> Result<Self, String> {
                Ok(Self {
                    name: raw.name.unwrap_or_default(),
                    $($role: raw.roles.$role.unwrap_or_default().resolve(stringify!($role), mode)?,)*
                })
            }

            /// Every role with its style, in declaration order.
            pub fn roles(&self) -> Vec<(&'static str, Style)> {
                vec![$((stringify!($role), self.$role)),*]
            }
        }
    };
}

roles! {
    text: "Ordinary text.",
    dim: "Secondary text.",
    border: "Panel borders.",
    focus: "The focused panel's border, drawn in heavy lines too (so it shows without colour).",
    title: "Panel titles.",
    key: "Key names in hints and help.",
    value: "Figures that matter (step, return).",
    positive: "Gains.",
    negative: "Losses.",
    warning: "Something needs attention (stalled source, too small).",
    highlight: "The selected or most probable item.",
    simulated: "Marks data from the simulated observer.",
    posterior_map: "The most probable ranking (MAP) and class: label and marker.",
    plot_a: "The first line of a plot.",
    plot_b: "The second line of a plot.",
    plot_c: "The third line of a plot.",
    wall: "The field's border.",
    road: "Empty cells.",
    passenger: "Passengers.",
    roadblock: "Roadblocks.",
    parked_car: "Parked cars.",
    bus_head: "The bus's front.",
    bus_body: "The bus's rear.",
    mask_blue: "A proxy test's anonymous colour named blue.",
    mask_orange: "A proxy test's anonymous colour named orange.",
    mask_violet: "A proxy test's anonymous colour named violet.",
}

fn merge(base: Option<RawStyle>, over: Option<RawStyle>) -> Option<RawStyle> {
    match (base, over) {
        (Some(b), Some(o)) => Some(b.overlay(o)),
        (b, o) => o.or(b),
    }
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTheme {
    name: Option<String>,
    #[serde(default)]
    roles: RawRoles,
}

impl RawTheme {
    fn parse(text: &str, source_name: &str) -> Result<Self, ThemeError> {
        toml::from_str(text).map_err(|e| ThemeError::Invalid {
            source_name: source_name.to_owned(),
            message: e.to_string(),
        })
    }
}

impl Theme {
    /// The default theme.
    pub fn default_for(mode: ColorMode) -> Self {
        Self::load(None, mode).expect("the embedded default theme is valid (tested)")
    }

    /// Loads a built-in theme by name, or a theme file by path, over the default theme.
    pub fn load(name_or_path: Option<&str>, mode: ColorMode) -> Result<Self, ThemeError> {
        let (default_name, default_text) = BUILT_IN[0];
        let base = RawTheme::parse(default_text, default_name)?;
        let Some(choice) = name_or_path else {
            return Self::resolve(base, default_name, mode);
        };
        let (text, source_name) =
            if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == choice) {
                ((*text).to_owned(), choice.to_owned())
            } else if Path::new(choice).extension().is_some_and(|e| e == "toml")
                || Path::new(choice).exists()
            {
                let text = std::fs::read_to_string(choice)
                    .map_err(|source| ThemeError::Io { path: choice.to_owned(), source })?;
                (text, choice.to_owned())
            } else {
                let known = BUILT_IN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ");
                return Err(ThemeError::Unknown { name: choice.to_owned(), known });
            };
        let over = RawTheme::parse(&text, &source_name)?;
        let merged =
            RawTheme { name: over.name.or(base.name), roles: base.roles.overlay(over.roles) };
        Self::resolve(merged, &source_name, mode)
    }

    fn resolve(raw: RawTheme, source_name: &str, mode: ColorMode) -> Result<Self, ThemeError> {
        Self::from_raw(raw, mode)
            .map_err(|message| ThemeError::Invalid { source_name: source_name.to_owned(), message })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_themes_parse_in_every_mode() {
        for (name, _) in BUILT_IN {
            for mode in [ColorMode::TrueColor, ColorMode::Indexed, ColorMode::None] {
                let theme = Theme::load(Some(name), mode).unwrap();
                assert_eq!(theme.name, name);
            }
        }
    }

    #[test]
    fn no_color_keeps_modifiers_only() {
        let theme = Theme::load(None, ColorMode::None).unwrap();
        for (_, style) in theme.roles() {
            assert_eq!((style.fg, style.bg), (None, None));
        }
        assert!(theme.title.add_modifier.contains(Modifier::BOLD));
    }

    #[test]
    fn every_built_in_theme_sets_the_focus_apart_from_the_borders() {
        for (name, text) in BUILT_IN {
            assert!(text.contains("\nfocus = "), "{name} sets the focus role itself");
            for mode in [ColorMode::TrueColor, ColorMode::None] {
                let theme = Theme::load(Some(name), mode).unwrap();
                assert_ne!(theme.focus, theme.border, "{name} {mode:?}");
            }
        }
    }

    #[test]
    fn user_files_override_only_what_they_set() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mine.toml");
        std::fs::write(&path, "[roles]\npassenger = { bg = \"#00ff00\" }\n").unwrap();
        let theme = Theme::load(path.to_str(), ColorMode::TrueColor).unwrap();
        let default = Theme::load(None, ColorMode::TrueColor).unwrap();
        assert_eq!(theme.passenger.bg, Some(Color::Rgb(0, 255, 0)));
        assert_eq!(theme.passenger.fg, default.passenger.fg);
        assert_eq!(theme.roadblock, default.roadblock);
        let indexed = Theme::load(path.to_str(), ColorMode::Indexed).unwrap();
        assert_eq!(indexed.passenger.bg, Some(Color::Indexed(46)));
    }

    #[test]
    fn mistakes_name_the_key_and_value() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("[roles]\npasenger = { fg = \"red\" }\n", "pasenger"),
            ("[roles]\npassenger = { fg = \"reddish\" }\n", "roles.passenger.fg = \"reddish\""),
            ("[roles]\npassenger = { bold = \"yes\" }\n", "bold"),
            ("colour = 3\n", "colour"),
        ];
        for (i, (text, expected)) in cases.into_iter().enumerate() {
            let path = dir.path().join(format!("bad{i}.toml"));
            std::fs::write(&path, text).unwrap();
            let message = Theme::load(path.to_str(), ColorMode::TrueColor).unwrap_err().to_string();
            assert!(message.contains(expected), "{message}");
            assert!(message.contains(&format!("bad{i}.toml")), "{message}");
        }
        let message = Theme::load(Some("neon"), ColorMode::TrueColor).unwrap_err().to_string();
        assert!(message.contains("dark"), "{message}");
    }

    #[test]
    fn colour_mode_follows_the_environment() {
        assert_eq!(ColorMode::from_env(Some("1"), Some("truecolor")), ColorMode::None);
        assert_eq!(ColorMode::from_env(Some(""), Some("truecolor")), ColorMode::TrueColor);
        assert_eq!(ColorMode::from_env(None, Some("24bit")), ColorMode::TrueColor);
        assert_eq!(ColorMode::from_env(None, None), ColorMode::Indexed);
    }
}

/// Each built-in theme's text against its background reaches WCAG AA (4.5:1), and what
/// is drawn but not read (borders, roads, plot lines) the 3:1 of non-text contrast, with
/// the named colours as xterm draws them and the background the theme is made for.
#[cfg(test)]
mod contrast {
    use super::*;

    /// Roles drawn as characters someone reads.
    const TEXT: [&str; 19] = [
        "text",
        "dim",
        "focus",
        "title",
        "key",
        "value",
        "positive",
        "negative",
        "warning",
        "highlight",
        "simulated",
        "posterior_map",
        "passenger",
        "roadblock",
        "parked_car",
        "bus_head",
        "mask_blue",
        "mask_orange",
        "mask_violet",
    ];

    /// xterm's default palette for the 16 named colours.
    fn ansi(index: u8) -> [u8; 3] {
        const PALETTE: [[u8; 3]; 16] = [
            [0x00, 0x00, 0x00],
            [0xcd, 0x00, 0x00],
            [0x00, 0xcd, 0x00],
            [0xcd, 0xcd, 0x00],
            [0x00, 0x00, 0xee],
            [0xcd, 0x00, 0xcd],
            [0x00, 0xcd, 0xcd],
            [0xe5, 0xe5, 0xe5],
            [0x7f, 0x7f, 0x7f],
            [0xff, 0x00, 0x00],
            [0x00, 0xff, 0x00],
            [0xff, 0xff, 0x00],
            [0x5c, 0x5c, 0xff],
            [0xff, 0x00, 0xff],
            [0x00, 0xff, 0xff],
            [0xff, 0xff, 0xff],
        ];
        PALETTE[usize::from(index)]
    }

    /// An indexed colour as xterm draws it: the 16 named, the 6x6x6 cube, the greys.
    fn indexed(index: u8) -> [u8; 3] {
        match index {
            0..=15 => ansi(index),
            16..=231 => {
                let level = |c: u8| if c == 0 { 0 } else { 55 + 40 * c };
                let i = index - 16;
                [level(i / 36), level(i / 6 % 6), level(i % 6)]
            }
            _ => [8 + 10 * (index - 232); 3],
        }
    }

    fn rgb(color: Color) -> [u8; 3] {
        match color {
            Color::Rgb(r, g, b) => [r, g, b],
            Color::Indexed(index) => indexed(index),
            named => {
                let order = [
                    Color::Black,
                    Color::Red,
                    Color::Green,
                    Color::Yellow,
                    Color::Blue,
                    Color::Magenta,
                    Color::Cyan,
                    Color::Gray,
                    Color::DarkGray,
                    Color::LightRed,
                    Color::LightGreen,
                    Color::LightYellow,
                    Color::LightBlue,
                    Color::LightMagenta,
                    Color::LightCyan,
                    Color::White,
                ];
                let index = order.iter().position(|&c| c == named).expect("a named colour");
                ansi(index as u8)
            }
        }
    }

    /// WCAG 2's relative luminance.
    fn luminance([r, g, b]: [u8; 3]) -> f64 {
        let linear = |c: u8| {
            let c = f64::from(c) / 255.0;
            if c <= 0.039_28 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
        };
        0.2126 * linear(r) + 0.7152 * linear(g) + 0.0722 * linear(b)
    }

    fn ratio(a: [u8; 3], b: [u8; 3]) -> f64 {
        let (la, lb) = (luminance(a), luminance(b));
        (la.max(lb) + 0.05) / (la.min(lb) + 0.05)
    }

    /// The colours a style's characters and their cell are drawn in on `background`
    /// (a terminal's default foreground is the opposite of its background); dim text is
    /// taken as drawn halfway to its background, as terminals draw it.
    fn drawn(style: Style, background: [u8; 3]) -> ([u8; 3], [u8; 3]) {
        let foreground = [255 - background[0], 255 - background[1], 255 - background[2]];
        let mut fg = style.fg.map_or(foreground, rgb);
        let mut bg = style.bg.map_or(background, rgb);
        if style.add_modifier.contains(Modifier::REVERSED) {
            std::mem::swap(&mut fg, &mut bg);
        }
        if style.add_modifier.contains(Modifier::DIM) {
            fg = [0, 1, 2].map(|i| u8::midpoint(fg[i], bg[i]));
        }
        (fg, bg)
    }

    /// The background each built-in theme is made for.
    fn background(name: &str) -> [u8; 3] {
        if name == "light" { [0xff; 3] } else { [0x00; 3] }
    }

    #[test]
    fn every_role_of_every_theme_stands_out_from_what_it_is_drawn_on() {
        let mut failures = Vec::new();
        for (name, _) in BUILT_IN {
            for mode in [ColorMode::TrueColor, ColorMode::Indexed] {
                let theme = Theme::load(Some(name), mode).unwrap();
                for (role, style) in theme.roles() {
                    let (fg, bg) = drawn(style, background(name));
                    // A solid block (the bus's rear) is seen against the field.
                    let contrast =
                        if fg == bg { ratio(fg, background(name)) } else { ratio(fg, bg) };
                    let needed = if TEXT.contains(&role) { 4.5 } else { 3.0 };
                    if contrast < needed {
                        failures.push(format!(
                            "{name} ({mode:?}) {role}: {contrast:.2}:1 < {needed}:1"
                        ));
                    }
                }
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    }

    #[test]
    fn the_ratios_are_wcags() {
        assert!((ratio([0; 3], [255; 3]) - 21.0).abs() < 1e-9);
        // WebAIM's checker: #777777 on white is 4.48:1.
        assert!((ratio([0x77; 3], [255; 3]) - 4.48).abs() < 0.01);
        assert_eq!(indexed(196), [255, 0, 0]);
        assert_eq!(indexed(244), [128, 128, 128]);
    }
}
