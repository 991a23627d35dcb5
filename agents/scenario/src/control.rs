//! What controls a robot: its law (by name, with the law's own parameters) and, optionally, the
//! process that runs it instead of the built-in `agent`.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A robot's control law: `controller = "paper"`, or `controller = { law = "paper", k1 = 6.0 }`
/// with parameters that the law itself validates (see [`crate::laws`]). A robot run by its own
/// [`AgentCommand`] may name a law the built-in registry does not know; its process reads the
/// parameters from the resolved scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// The law's name.
    pub law: String,
    /// The law's parameters (empty for the string form).
    pub params: toml::Table,
}

impl ControllerSpec {
    /// A law by name, without parameters.
    pub fn named(law: &str) -> Self {
        Self {
            law: law.to_string(),
            params: toml::Table::new(),
        }
    }
}

impl Serialize for ControllerSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.params.is_empty() {
            return s.serialize_str(&self.law);
        }
        let mut t = toml::Table::new();
        t.insert("law".into(), toml::Value::String(self.law.clone()));
        t.extend(self.params.clone());
        t.serialize(s)
    }
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        match toml::Value::deserialize(d)? {
            toml::Value::String(law) => Ok(Self::named(&law)),
            toml::Value::Table(mut t) => match t.remove("law") {
                Some(toml::Value::String(law)) => Ok(Self { law, params: t }),
                Some(other) => Err(D::Error::custom(format!(
                    "`law` must be a law's name, not {}",
                    other.type_str()
                ))),
                None => Err(D::Error::custom(
                    "a controller table needs `law = \"NAME\"` besides the law's parameters",
                )),
            },
            other => Err(D::Error::custom(format!(
                "expected a law's name or a table `{{ law = \"NAME\", ... }}`, not {}",
                other.type_str()
            ))),
        }
    }
}

/// The process that controls a robot instead of the built-in `agent`: `agent = { command =
/// ["python3", "-m", "formation_agent.paper"], env = { KEY = "VALUE" } }` on the plant's host,
/// `agent = { program = "NAME" }` on another host (both may be given, each used where it
/// applies). `spawn` starts it
/// with the same arguments as the built-in agent (`--sim NAME --scenario FILE --robot ID --wait
/// MODE`, and for a joining robot `--leader ID --separation M --bearing-deg DEG`), resolving the
/// program through `PATH` (so an activated virtual environment is used), and watches, stops and
/// reports it exactly like a built-in agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentCommand {
    /// The program and its first arguments, for a robot whose agent runs on the plant's host
    /// (empty when only [`AgentCommand::program`] is given).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
    /// For a robot whose agent runs on another host (`spawn --remote`): the name of one of the
    /// programs that host's daemon declares (`formation-host serve --agent NAME=...`). A
    /// command line is never sent to another host to run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub program: Option<String>,
    /// Environment variables set for it (besides the orchestrator's own).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub env: BTreeMap<String, String>,
    /// The folder that a relative program (`./my-agent`) or argument (`my_agent.py`) naming a
    /// file there is taken from: the folder of the scenario file that names it, filled in when
    /// the file is loaded (and written into the resolved `scenario.toml`); `None` for a built-in
    /// scenario or a joiner's command. The agent itself runs in the orchestrator's folder, where
    /// iceoryx2 looks for its configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<std::path::PathBuf>,
}
