//! One line of parts that may not all fit (a status line, a panel's title): the parts
//! that matter least go first, a part that may be cut is cut with `…` to the width left,
//! and the parts kept stay in their order.

use ratatui::text::{Line, Span};

/// How much a part matters when the line is too narrow for all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Rank {
    /// Dropped first (detail that the wide layouts show).
    Low,
    Middle,
    /// Kept while anything is (the numbers that matter).
    High,
}

/// A piece of a line: its spans, its rank, and whether it may be cut short rather than
/// dropped.
#[derive(Debug, Clone)]
pub struct Part<'a> {
    pub spans: Vec<Span<'a>>,
    pub rank: Rank,
    pub cuttable: bool,
}

/// The narrowest a cut part is drawn (its `…` included); narrower, it goes.
const NARROWEST_CUT: usize = 6;

impl<'a> Part<'a> {
    pub fn new(rank: Rank, spans: impl Into<Vec<Span<'a>>>) -> Self {
        Self { spans: spans.into(), rank, cuttable: false }
    }

    /// One span.
    pub fn one(rank: Rank, span: Span<'a>) -> Self {
        Self::new(rank, vec![span])
    }

    /// This part, cut short with `…` when it does not fit whole.
    #[must_use]
    pub fn cuttable(self) -> Self {
        Self { cuttable: true, ..self }
    }

    fn width(&self) -> usize {
        self.spans.iter().map(Span::width).sum()
    }

    /// The part in at most `width` columns, its end replaced by `…`.
    fn cut(&self, width: usize) -> Vec<Span<'a>> {
        let mut left = width.saturating_sub(1);
        let mut spans = Vec::new();
        let mut last_style = None;
        for span in &self.spans {
            let mut text = String::new();
            for c in span.content.chars() {
                let w = Span::raw(c.to_string()).width();
                if w > left {
                    break;
                }
                left -= w;
                text.push(c);
            }
            let whole = text.len() == span.content.len();
            last_style = Some(span.style);
            if !text.is_empty() {
                spans.push(Span::styled(text, span.style));
            }
            if !whole {
                break;
            }
        }
        spans.push(Span::styled("…", last_style.unwrap_or_default()));
        spans
    }
}

/// The parts that fit in `width` columns, in their order: all when they fit; else taken
/// by rank (earlier before later among equals), each kept whole while it fits, the first
/// cuttable one that does not cut to the width left (the parts after it get nothing).
pub fn fit<'a>(parts: &[Part<'a>], width: usize) -> Line<'a> {
    let widths: Vec<usize> = parts.iter().map(Part::width).collect();
    if widths.iter().sum::<usize>() <= width {
        return Line::from(parts.iter().flat_map(|p| p.spans.clone()).collect::<Vec<_>>());
    }
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(parts[i].rank));
    let mut shown: Vec<Option<Vec<Span<'a>>>> = vec![None; parts.len()];
    let mut used = 0;
    for i in order {
        let left = width - used;
        if widths[i] <= left {
            shown[i] = Some(parts[i].spans.clone());
            used += widths[i];
        } else if parts[i].cuttable && left >= NARROWEST_CUT {
            shown[i] = Some(parts[i].cut(left));
            used = width;
        }
    }
    Line::from(shown.into_iter().flatten().flatten().collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(line: &Line) -> String {
        line.spans.iter().map(|s| s.content.as_ref()).collect()
    }

    fn parts() -> Vec<Part<'static>> {
        vec![
            Part::one(Rank::Middle, Span::raw("a long source label")).cuttable(),
            Part::one(Rank::Low, Span::raw(" · 30 fps")),
            Part::one(Rank::High, Span::raw(" · ▶ 2.0 s")),
            Part::one(Rank::High, Span::raw(" · return +6")),
        ]
    }

    #[test]
    fn all_parts_fit_in_their_order() {
        let all = "a long source label · 30 fps · ▶ 2.0 s · return +6";
        assert_eq!(text(&fit(&parts(), 60)), all);
        assert_eq!(text(&fit(&parts(), all.chars().count())), all);
    }

    #[test]
    fn the_lowest_go_first_and_a_cuttable_part_is_cut() {
        let line = fit(&parts(), 41);
        assert_eq!(text(&line), "a long source label · ▶ 2.0 s · return +6");
        let cut = fit(&parts(), 32);
        assert_eq!(text(&cut), "a long so… · ▶ 2.0 s · return +6", "before the lower part");
        assert_eq!(cut.width(), 32);
    }

    #[test]
    fn a_cut_too_short_to_read_goes_and_what_matters_stays() {
        assert_eq!(text(&fit(&parts(), 25)), " · ▶ 2.0 s · return +6");
        assert_eq!(text(&fit(&parts(), 12)), " · ▶ 2.0 s", "the earlier of equals first");
        assert_eq!(text(&fit(&parts(), 0)), "");
    }

    #[test]
    fn a_cut_keeps_the_styles_of_its_spans() {
        use ratatui::style::{Modifier, Style};
        let bold = Style::new().add_modifier(Modifier::BOLD);
        let part =
            Part::new(Rank::Low, vec![Span::raw("ab"), Span::styled("cdefgh", bold)]).cuttable();
        let line = fit(&[part], 6);
        assert_eq!(text(&line), "abcde…");
        assert_eq!(line.spans[1].style, bold);
        assert_eq!(line.spans[2].style, bold);
    }
}
