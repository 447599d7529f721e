//! Text for people: an error and its causes on one line, counts with their nouns.

use std::error::Error;

/// The error and its causes joined by ": ", leaving out a cause whose text the message
/// before it already ends with (errors that quote their source in their own message).
pub fn one_line(error: &(dyn Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let cause_text = cause.to_string();
        if !text.ends_with(&cause_text) {
            text.push_str(": ");
            text.push_str(&cause_text);
        }
        source = cause.source();
    }
    text
}

/// `n` and the noun, singular for one.
pub fn counted(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// The first `shown` items joined by ", ", then "and N more": a list that stays one
/// readable line however many items there are.
pub fn first_of(items: &[String], shown: usize) -> String {
    match items.len().checked_sub(shown) {
        Some(more) if more > 0 => format!("{} and {more} more", items[..shown].join(", ")),
        _ => items.join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_list_shows_its_first_items_and_counts_the_rest() {
        let items: Vec<String> = (0..250).map(|i| format!("p{i:03}: 2")).collect();
        assert_eq!(first_of(&items[..3], 4), "p000: 2, p001: 2, p002: 2");
        assert_eq!(first_of(&items[..4], 4), "p000: 2, p001: 2, p002: 2, p003: 2");
        assert_eq!(first_of(&items, 2), "p000: 2, p001: 2 and 248 more");
        assert_eq!(first_of(&[], 2), "");
    }
}
