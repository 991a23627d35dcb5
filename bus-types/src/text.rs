//! Words of the messages every process prints.

/// `n` and the noun, singular for one: `count(1, "robot")` is "1 robot", `count(3, "robot")`
/// "3 robots". For the nouns the messages count (robot, tick, agent, host, run, simulation,
/// command, process): their plurals take an `s` (`process` an `es`).
pub fn count(n: usize, noun: &str) -> String {
    match (n, noun.ends_with('s')) {
        (1, _) => format!("1 {noun}"),
        (_, true) => format!("{n} {noun}es"),
        (_, false) => format!("{n} {noun}s"),
    }
}

#[cfg(test)]
mod tests {
    use super::count;

    #[test]
    fn one_is_singular() {
        assert_eq!(count(1, "robot"), "1 robot");
        assert_eq!(count(0, "robot"), "0 robots");
        assert_eq!(count(64, "tick"), "64 ticks");
        assert_eq!(count(2, "process"), "2 processes");
    }
}
