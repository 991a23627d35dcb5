//! A scenario field named by its path (`link.delay_ticks`, `robots[1].controller.k1`,
//! `reference.speed[0].value`), set in the scenario's TOML table.
//!
//! `robots[N]` is the robot of id `N` (the id the logs and `summary.json` use); in any other
//! array `[N]` is the element at position `N`, from 0. A key that is missing is created (a
//! field the file left to its default); whether the scenario has that field at all is for the
//! scenario's own parser to say, which refuses unknown fields by name. A controller given by
//! name (`controller = "paper"`) is the table `{ law = "paper" }` for a path that goes into it.

use std::fmt;

/// One step of a path: a key, then the indices after it (`robots[1]`: `robots`, `[1]`).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Step {
    key: String,
    indices: Vec<usize>,
}

/// A parsed path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldPath {
    text: String,
    steps: Vec<Step>,
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

impl FieldPath {
    /// Parses `a.b[2].c`; keys are letters, digits, `_` and `-`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = |why: &str| Err(format!("`{text}` is not a field path ({why})"));
        if text.is_empty() {
            return bad("empty");
        }
        let mut steps = Vec::new();
        for part in text.split('.') {
            let (key, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
            if key.is_empty()
                || !key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return bad(
                    "a key is empty or has a character other than letters, digits, _ and -",
                );
            }
            let mut indices = Vec::new();
            while !rest.is_empty() {
                let Some(close) = rest.find(']').filter(|_| rest.starts_with('[')) else {
                    return bad("an index is not written `[N]`");
                };
                let Ok(i) = rest[1..close].parse::<usize>() else {
                    return bad("an index is not a whole number");
                };
                indices.push(i);
                rest = &rest[close + 1..];
            }
            steps.push(Step {
                key: key.to_string(),
                indices,
            });
        }
        Ok(Self {
            text: text.to_string(),
            steps,
        })
    }

    /// The first key (`link` of `link.seed`).
    pub fn first_key(&self) -> &str {
        &self.steps[0].key
    }

    /// The keys after the first, for a path whose first key is not a scenario field
    /// (`formation.robots`): `robots`, or `None` when there are indices or more keys.
    pub fn second_key_only(&self) -> Option<&str> {
        match self.steps.as_slice() {
            [first, second] if first.indices.is_empty() && second.indices.is_empty() => {
                Some(&second.key)
            }
            _ => None,
        }
    }

    /// Sets the field this path names in `root` (a scenario as a TOML table) to `value`.
    pub fn set(&self, root: &mut toml::Table, value: toml::Value) -> Result<(), String> {
        let mut table = root;
        let last = self.steps.len() - 1;
        for (n, step) in self.steps.iter().enumerate() {
            let at_root = n == 0;
            let going_on = n < last || !step.indices.is_empty();
            if !going_on {
                table.insert(step.key.clone(), value);
                return Ok(());
            }
            let slot = table
                .entry(step.key.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            // A law by name is the table of that law without parameters.
            if step.key == "controller" && step.indices.is_empty() {
                if let toml::Value::String(law) = slot {
                    let mut t = toml::Table::new();
                    t.insert("law".into(), toml::Value::String(std::mem::take(law)));
                    *slot = toml::Value::Table(t);
                }
            }
            let mut here = slot;
            for (k, &i) in step.indices.iter().enumerate() {
                let toml::Value::Array(items) = here else {
                    return Err(format!("`{}` is not an array", step.key));
                };
                let pos = if at_root && step.key == "robots" && k == 0 {
                    robot_position(items, i)?
                } else if i < items.len() {
                    i
                } else {
                    return Err(format!(
                        "`{}` has {} element(s); [{i}] is past its end (indices count from 0)",
                        step.key,
                        items.len()
                    ));
                };
                let is_last = n == last && k + 1 == step.indices.len();
                if is_last {
                    items[pos] = value;
                    return Ok(());
                }
                here = &mut items[pos];
            }
            let toml::Value::Table(next) = here else {
                return Err(format!(
                    "`{}` is {}, not a table",
                    step.key,
                    here.type_str()
                ));
            };
            table = next;
        }
        unreachable!("the last step returns")
    }
}

/// The position in `robots` of the robot of id `id`.
fn robot_position(robots: &[toml::Value], id: usize) -> Result<usize, String> {
    let id_of = |r: &toml::Value| r.get("id").and_then(toml::Value::as_integer);
    robots
        .iter()
        .position(|r| id_of(r) == Some(id as i64))
        .ok_or_else(|| {
            let ids: Vec<String> = robots
                .iter()
                .filter_map(id_of)
                .map(|i| i.to_string())
                .collect();
            format!(
                "the scenario has no robot of id {id} (`robots[N]` is the robot of id N; ids: {})",
                ids.join(", ")
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn a_path_sets_nested_keys_robots_by_id_and_array_elements_by_position() {
        let mut t = table(
            "link = { seed = 0 }\n[[robots]]\nid = 0\n[[robots]]\nid = 4\ncontroller = \"paper\"\n\
             [reference]\nspeed = [{ value = 5.0 }]\n",
        );
        let set = |t: &mut toml::Table, p: &str, v: toml::Value| FieldPath::parse(p)?.set(t, v);
        set(&mut t, "link.seed", 7.into()).unwrap();
        set(&mut t, "robots[4].controller.k1", 6.0.into()).unwrap();
        set(&mut t, "reference.speed[0].value", 3.0.into()).unwrap();
        set(&mut t, "plant.load_change.mass", 2.0.into()).unwrap();
        assert_eq!(t["link"]["seed"].as_integer(), Some(7));
        let c = &t["robots"][1]["controller"];
        assert_eq!(c["law"].as_str(), Some("paper"));
        assert_eq!(c["k1"].as_float(), Some(6.0));
        assert_eq!(t["reference"]["speed"][0]["value"].as_float(), Some(3.0));
        assert_eq!(t["plant"]["load_change"]["mass"].as_float(), Some(2.0));
        let e = set(&mut t, "robots[2].pose.x", 1.0.into()).unwrap_err();
        assert!(
            e.contains("no robot of id 2") && e.contains("ids: 0, 4"),
            "{e}"
        );
        let e = set(&mut t, "reference.speed[3].value", 1.0.into()).unwrap_err();
        assert!(e.contains("past its end"), "{e}");
        for bad in ["", "a..b", "a[x]", "a[1", "a b"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad}");
        }
    }
}
