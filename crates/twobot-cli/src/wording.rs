//! The wording of the one-line summaries the subcommands print.

/// `n` and the noun, plural unless `n` is 1: `count(1, "iteration")` is "1 iteration".
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_is_singular_and_every_other_count_plural() {
        assert_eq!(super::count(1, "iteration"), "1 iteration");
        assert_eq!(super::count(0, "step"), "0 steps");
        assert_eq!(super::count(25, "step"), "25 steps");
    }
}
