//! Numbers on the command line: every count is bounded, its error states the bounds, and
//! a negative number reaches the argument's own check instead of clap's tip to write
//! `-- -5`.

use std::fmt::Display;
use std::str::FromStr;

/// Lets every option that takes a value take a negative number as that value (clap
/// otherwise reads `--epochs -5` as an unknown option `-5` and suggests `-- -5`), so that
/// the value's parser says what is wrong with it. A size (`WxH`) is two numbers, not
/// one, so it takes any value beginning with `-` (`--size -80x24`).
pub(super) fn negative_numbers_are_values(command: clap::Command) -> clap::Command {
    command
        .mut_args(|arg| {
            let size = arg.get_value_names().is_some_and(|names| names == ["WxH"]);
            match arg.get_action().takes_values() {
                true if size => arg.allow_hyphen_values(true),
                true => arg.allow_negative_numbers(true),
                false => arg,
            }
        })
        .mut_subcommands(negative_numbers_are_values)
}

/// A parser of a count: a whole number from `min` to `max`; anything else (a negative
/// number, a fraction, a word, a number past `max`) is refused with the bounds.
pub(super) fn count<T>(
    min: T,
    max: T,
) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: FromStr + PartialOrd + Display + Copy + Send + Sync + 'static,
{
    move |text| {
        text.trim()
            .parse::<T>()
            .ok()
            .filter(|n| (min..=max).contains(n))
            .ok_or_else(|| format!("expected a whole number from {min} to {max}"))
    }
}

/// A parser of a seed: any whole number from 0 to 2^64 - 1.
pub(super) fn seed(text: &str) -> Result<u64, String> {
    text.trim()
        .parse()
        .map_err(|_| format!("expected a seed: a whole number from 0 to {}", u64::MAX))
}

#[cfg(test)]
mod tests {
    use std::any::TypeId;

    use clap::CommandFactory as _;

    use super::*;

    /// Every option of `command` and its subcommands that takes a whole number, with the
    /// words that reach it (`["train", "--epochs"]`).
    fn whole_number_options(command: &clap::Command, path: &[String]) -> Vec<Vec<String>> {
        let integers =
            [TypeId::of::<usize>(), TypeId::of::<u64>(), TypeId::of::<u32>(), TypeId::of::<u16>()];
        let mut found: Vec<Vec<String>> = command
            .get_arguments()
            .filter(|arg| integers.iter().any(|&id| arg.get_value_parser().type_id() == id))
            .filter_map(|arg| arg.get_long())
            .map(|long| path.iter().cloned().chain([format!("--{long}")]).collect())
            .collect();
        for sub in command.get_subcommands() {
            let mut deeper = path.to_vec();
            deeper.push(sub.get_name().to_owned());
            found.extend(whole_number_options(sub, &deeper));
        }
        found
    }

    #[test]
    fn a_count_outside_its_bounds_is_refused_with_them() {
        let epochs = count(1_usize, 10_000);
        assert_eq!(epochs("40"), Ok(40));
        assert_eq!(epochs(" 10000 "), Ok(10_000));
        for bad in ["0", "10001", "-5", "1.5", "many", "", "99999999999999999999999"] {
            assert_eq!(epochs(bad), Err("expected a whole number from 1 to 10000".to_owned()));
        }
        assert_eq!(seed("18446744073709551615"), Ok(u64::MAX));
        assert!(seed("-1").unwrap_err().contains("from 0 to 18446744073709551615"));
    }

    #[test]
    fn every_whole_number_option_states_its_bounds_and_refuses_a_negative_number_plainly() {
        let command = negative_numbers_are_values(crate::cli::Cli::command());
        let options = whole_number_options(&command, &[]);
        assert!(options.len() > 40, "{options:?}");
        let refusal = |words: &[String], value: &str| {
            let mut line = vec!["empathic".to_owned()];
            line.extend(words.iter().cloned());
            line.push(value.to_owned());
            match command.clone().try_get_matches_from(&line) {
                Ok(_) => format!("{line:?} was taken"),
                Err(error) => error.to_string(),
            }
        };
        for words in &options {
            let seed = words.last().is_some_and(|flag| flag.ends_with("seed"));
            let bounds = if seed {
                "expected a seed: a whole number from 0 to"
            } else {
                "expected a whole number from"
            };
            let negative = refusal(words, "-5");
            assert!(negative.contains(bounds), "{words:?}: {negative}");
            assert!(!negative.contains("-- -5"), "{words:?}: {negative}");
            if !seed {
                let huge = refusal(words, "1000000000");
                assert!(huge.contains(bounds), "{words:?}: {huge}");
            }
        }
        let size: Vec<String> = ["render", "--size"].map(str::to_owned).to_vec();
        let negative = refusal(&size, "-80x24");
        assert!(negative.contains("\"-80\" in \"-80x24\" is not a size"), "{negative}");
        assert!(!negative.contains("unexpected argument"), "{negative}");
    }
}
