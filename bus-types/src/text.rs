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

/// Robot ids for a message, in the order given, runs of three or more consecutive ids as
/// ranges: `ids(&[0, 1, 2, 3, 7, 9, 10])` is "0-3, 7, 9, 10". Every id is named, and a group
/// of a thousand robots takes a few characters rather than a screenful.
pub fn ids(ids: &[u32]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j].wrapping_add(1) {
            j += 1;
        }
        match j - i {
            0 => parts.push(ids[i].to_string()),
            1 => parts.extend([ids[i].to_string(), ids[j].to_string()]),
            _ => parts.push(format!("{}-{}", ids[i], ids[j])),
        }
        i = j + 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::{count, ids};

    #[test]
    fn runs_of_ids_are_ranges() {
        assert_eq!(ids(&[]), "");
        assert_eq!(ids(&[4]), "4");
        assert_eq!(ids(&[0, 1, 2]), "0-2");
        assert_eq!(ids(&[0, 1, 2, 3, 7, 9, 10]), "0-3, 7, 9, 10");
        assert_eq!(
            ids(&[5, 3, 4, 980, 981, 982, 1959]),
            "5, 3, 4, 980-982, 1959"
        );
        let group: Vec<u32> = (980..1960).collect();
        assert_eq!(ids(&group), "980-1959");
    }

    #[test]
    fn one_is_singular() {
        assert_eq!(count(1, "robot"), "1 robot");
        assert_eq!(count(0, "robot"), "0 robots");
        assert_eq!(count(64, "tick"), "64 ticks");
        assert_eq!(count(2, "process"), "2 processes");
    }
}
