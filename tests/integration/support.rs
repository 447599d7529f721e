//! Helpers shared by the integration tests.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use empathic::ui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::style::{Color, Modifier, Style};

/// What a style shows: colours (reset counts as none) and modifiers.
fn look(style: Style) -> (Option<Color>, Option<Color>, Modifier) {
    let shown = |c: Option<Color>| c.filter(|&c| c != Color::Reset);
    (shown(style.fg), shown(style.bg), style.add_modifier)
}

/// The theme roles that look like `style` ("plain" for none), joined by `|`.
fn roles_of(theme: &Theme, style: Style) -> String {
    if look(style) == look(Style::default()) {
        return "plain".to_owned();
    }
    let names: Vec<&str> = theme
        .roles()
        .into_iter()
        .filter(|(_, s)| look(*s) == look(style))
        .map(|(n, _)| n)
        .collect();
    if names.is_empty() { format!("{style:?}") } else { names.join("|") }
}

/// Runs the built binary with `args`.
pub fn empathic(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_empathic"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// A finished command's standard output as text.
pub fn stdout(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// A finished command's standard error as text.
pub fn stderr(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A file of the authors' reference data.
pub fn reference(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference").join(relative)
}

/// Each row's runs of equally styled cells, named by theme role, for style snapshots.
pub fn style_runs(buf: &Buffer, theme: &Theme) -> String {
    let mut out = String::new();
    for y in buf.area.top()..buf.area.bottom() {
        let mut runs: Vec<(u16, u16, String)> = Vec::new();
        for x in buf.area.left()..buf.area.right() {
            let style = buf[(x, y)].style();
            let role = roles_of(theme, style);
            match runs.last_mut() {
                Some((_, end, last)) if *last == role => *end = x,
                _ => runs.push((x, x, role)),
            }
        }
        let row: Vec<String> = runs.iter().map(|(a, b, role)| format!("{a}-{b} {role}")).collect();
        let _ = writeln!(out, "{y:>2}: {}", row.join(", "));
    }
    out
}
