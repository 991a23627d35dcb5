//! Reading a scenario: by built-in name or file path (a file's size bounded before it is read),
//! parsed from TOML with every error on one line, validated and resolved; and written back as
//! TOML.

use std::path::Path;

use crate::error::{ScenarioError, ScenarioFileError};
use crate::model::Scenario;

/// The built-in scenarios, selectable by name: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "wedge-s-curve",
        include_str!("../../../scenarios/wedge-s-curve.toml"),
    ),
    (
        "wedge-right-angle",
        include_str!("../../../scenarios/wedge-right-angle.toml"),
    ),
];

impl Scenario {
    /// Reads a scenario by built-in name or file path, validates it and resolves it.
    pub fn load(name_or_path: &str) -> Result<Self, ScenarioFileError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml(text, &format!("built-in scenario {name}"));
        }
        let path = Path::new(name_or_path);
        let origin = path.display().to_string();
        let text = read_bounded(path, &origin).map_err(|e| match e {
            Read::Io(e) => {
                let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
                ScenarioFileError {
                    origin: name_or_path.to_string(),
                    problem: ScenarioError::Syntax(format!(
                        "cannot read the file ({e}); it is not a built-in scenario either (built-in: {})",
                        names.join(", ")
                    )),
                }
            }
            Read::Limit(e) => e,
        })?;
        let mut scenario = Self::from_toml(&text, &origin)?;
        scenario.anchor_agents_at(path);
        Ok(scenario)
    }

    /// The text of a scenario by built-in name or file path, as written (neither validated nor
    /// resolved): for a tool that changes fields before [`Scenario::from_toml`] (a sweep).
    pub fn text_of(name_or_path: &str) -> Result<String, ScenarioFileError> {
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Ok(text.to_string());
        }
        let path = Path::new(name_or_path);
        read_bounded(path, &path.display().to_string()).map_err(|e| match e {
            Read::Io(e) => ScenarioFileError {
                origin: name_or_path.to_string(),
                problem: ScenarioError::Syntax(format!("cannot read the file ({e})")),
            },
            Read::Limit(e) => e,
        })
    }

    /// Relative programs and arguments of a robot's own agent that name files beside the
    /// scenario file `file` are those files, wherever the orchestrator is started.
    pub fn anchor_agents_at(&mut self, file: &Path) {
        let folder = std::path::absolute(file)
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf));
        let groups = self.groups.iter_mut().filter_map(|g| g.agent.as_mut());
        for a in self
            .robots
            .iter_mut()
            .filter_map(|r| r.agent.as_mut())
            .chain(groups)
        {
            a.dir = match (a.dir.take(), &folder) {
                (Some(d), Some(f)) if d.is_relative() => Some(f.join(d)),
                (None, f) => f.clone(),
                (d, _) => d,
            };
        }
    }

    /// Parses, validates and resolves a scenario; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioFileError> {
        let wrap = |problem| ScenarioFileError {
            origin: origin.to_string(),
            problem,
        };
        crate::limits::check_text_size(text, origin)?;
        let mut scenario: Scenario =
            serde_path_to_error::deserialize(toml::Deserializer::new(text))
                .map_err(|e| wrap(ScenarioError::Syntax(one_line(&e, text))))?;
        // In id order (as resolved), so that looking a robot up is a bisection.
        scenario.robots.sort_by_key(|r| r.id);
        scenario.validate().map_err(wrap)?;
        Ok(scenario.resolved())
    }

    /// The scenario as TOML, every default filled in.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }
}

/// A TOML error on one line: the dotted path of the field it is about, the message, then where
/// it is in the file.
fn one_line(e: &serde_path_to_error::Error<toml::de::Error>, text: &str) -> String {
    let inner = e.inner();
    let msg = inner.message().trim();
    let path = e.path().to_string();
    let field = match (path.as_str(), inner.span()) {
        // A parse error (before serde saw a field): the key on the line, if there is one.
        ("" | ".", Some(span)) => key_before(text, span.start)
            .filter(|k| !msg.contains(&format!("`{k}`")))
            .map_or(String::new(), |k| format!("`{k}`: ")),
        ("" | ".", None) => String::new(),
        (p, _) => format!("{p}: "),
    };
    match inner.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            let line_start = text[..span.start.min(text.len())]
                .rfind('\n')
                .map_or(0, |i| i + 1);
            let column = text[line_start..span.start.min(text.len())].chars().count() + 1;
            format!("{field}{msg} (at line {line}, column {column})")
        }
        None => format!("{field}{msg}"),
    }
}

/// The key whose value starts at byte `at` of `text`: the bare key before the nearest `=` on
/// the same line, left of `at`.
fn key_before(text: &str, at: usize) -> Option<&str> {
    let at = (0..=at.min(text.len()))
        .rev()
        .find(|i| text.is_char_boundary(*i))?;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let left = &text[line_start..at];
    let key = left[..left.rfind('=')?].trim_end();
    let start = key
        .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |i| i + 1);
    Some(&key[start..]).filter(|k| !k.is_empty())
}

/// Why [`read_bounded`] could not read a file.
enum Read {
    /// It cannot be read.
    Io(std::io::Error),
    /// It is larger than a scenario may be.
    Limit(ScenarioFileError),
}

/// The text of the scenario file at `path`: its size is checked (`stat`) before it is read, and
/// no more than [`crate::limits::MAX_SCENARIO_BYTES`] are read (a file that grows, or a device
/// without a size, is refused at the limit too).
fn read_bounded(path: &Path, origin: &str) -> Result<String, Read> {
    use std::io::Read as _;
    let max = crate::limits::MAX_SCENARIO_BYTES;
    let file = std::fs::File::open(path).map_err(Read::Io)?;
    let len = file.metadata().map_err(Read::Io)?.len();
    crate::limits::check_len(len, origin).map_err(Read::Limit)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(Read::Io)?;
    if bytes.len() as u64 > max {
        return Err(Read::Limit(ScenarioFileError {
            origin: origin.to_string(),
            problem: ScenarioError::Syntax(format!(
                "the file holds more than the {max} bytes ({} MiB) a scenario may have (read up to there: it said its size was {len} bytes)",
                max >> 20
            )),
        }));
    }
    String::from_utf8(bytes).map_err(|e| {
        Read::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("it is not UTF-8 text: {e}"),
        ))
    })
}
