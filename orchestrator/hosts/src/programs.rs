//! The agent programs a host's daemon may run: declared by the host's operator
//! (`serve --agent NAME=PROGRAM [ARGS]`, `serve --agents FILE`), asked for by name. A program
//! is never named over the network: a simulation's robot or joiner gives one of these names,
//! and an unknown name is refused with the list of what the host offers. The built-in `agent`
//! is always offered, as [`BUILTIN_PROGRAM`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context as _};
use bus_types::orchestrator_to_host::{check_program_name, BUILTIN_PROGRAM};
use serde::Deserialize;

/// One declared program: what the daemon starts, with the agent's arguments appended.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Program {
    /// The program and its first arguments (a program without `/` is looked up in the daemon's
    /// PATH).
    pub command: Vec<String>,
    /// Environment variables set for it (besides the daemon's own).
    #[serde(default)]
    pub env: BTreeMap<String, String>,
}

/// The file of `serve --agents FILE`: `[programs.NAME]` tables of [`Program`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProgramsFile {
    #[serde(default)]
    programs: BTreeMap<String, Program>,
}

/// Largest `--agents` file read, in bytes.
const MAX_FILE_BYTES: u64 = 64 * 1024;

/// What this host offers.
#[derive(Debug, Clone)]
pub struct Programs {
    host: String,
    builtin: PathBuf,
    declared: BTreeMap<String, Program>,
}

impl Programs {
    /// The built-in agent of `bin_dir`, the `--agent` declarations and those of `file`.
    pub fn new(
        host: &str,
        bin_dir: &Path,
        declarations: &[String],
        file: Option<&Path>,
    ) -> anyhow::Result<Self> {
        let mut me = Programs {
            host: host.to_string(),
            builtin: bin_dir.join("agent"),
            declared: BTreeMap::new(),
        };
        if let Some(f) = file {
            let len = std::fs::metadata(f)
                .with_context(|| format!("cannot read {}", f.display()))?
                .len();
            if len > MAX_FILE_BYTES {
                bail!(
                    "{}: {len} bytes, more than the {MAX_FILE_BYTES} a programs file may have",
                    f.display()
                );
            }
            let text = std::fs::read_to_string(f)
                .with_context(|| format!("cannot read {}", f.display()))?;
            let parsed: ProgramsFile =
                toml::from_str(&text).map_err(|e| anyhow!("{}: {e}", f.display()))?;
            for (name, p) in parsed.programs {
                me.declare(&name, p)
                    .with_context(|| format!("{}: [programs.{name}]", f.display()))?;
            }
        }
        for d in declarations {
            let (name, line) = d.split_once('=').ok_or_else(|| {
                anyhow!("--agent {d}: not NAME=PROGRAM [ARGS] (say, paper-py=\"python3 -m formation_agent.paper\")")
            })?;
            let command = shlex::split(line)
                .ok_or_else(|| anyhow!("--agent {d}: `{line}` is not a valid command line"))?;
            me.declare(
                name,
                Program {
                    command,
                    env: BTreeMap::new(),
                },
            )
            .with_context(|| format!("--agent {d}"))?;
        }
        Ok(me)
    }

    fn declare(&mut self, name: &str, p: Program) -> anyhow::Result<()> {
        check_program_name(name).map_err(|e| anyhow!(e))?;
        if name == BUILTIN_PROGRAM {
            bail!("`{BUILTIN_PROGRAM}` is the built-in agent's name, always offered");
        }
        let Some(program) = p.command.first() else {
            bail!("the command line is empty");
        };
        if !program_exists(program) {
            bail!("program `{program}` is not found (not a file, nor in PATH)");
        }
        if self.declared.insert(name.to_string(), p).is_some() {
            bail!("program `{name}` is declared twice");
        }
        Ok(())
    }

    /// The names offered, the built-in first.
    pub fn offered(&self) -> Vec<&str> {
        std::iter::once(BUILTIN_PROGRAM)
            .chain(self.declared.keys().map(String::as_str))
            .collect()
    }

    /// The program named `name` (`None`: the built-in), or why not: the refusal names it and
    /// lists what this host offers.
    pub fn get(&self, name: Option<&str>) -> Result<Program, String> {
        match name {
            None | Some(BUILTIN_PROGRAM) => Ok(Program {
                command: vec![self.builtin.display().to_string()],
                env: BTreeMap::new(),
            }),
            Some(n) => self.declared.get(n).cloned().ok_or_else(|| {
                format!(
                    "host {} does not offer a program `{n}`; it offers: {}",
                    self.host,
                    self.offered().join(", ")
                )
            }),
        }
    }

    /// The program robot `id` of `scenario` asks for: its `agent.program`, or the built-in for
    /// a robot without an `agent`. A robot whose agent is only a command line is refused.
    pub fn for_robot(&self, scenario: &scenario::Scenario, id: u32) -> Result<Program, String> {
        match scenario.robot(id).and_then(|r| r.agent.as_ref()) {
            None => self.get(None),
            Some(a) => match &a.program {
                Some(name) => self.get(Some(name)),
                None => Err(format!(
                    "robot {id}'s agent is a command line, which host {} does not run; name one of its programs with `agent = {{ program = \"NAME\" }}` (it offers: {})",
                    self.host,
                    self.offered().join(", ")
                )),
            },
        }
    }

    /// One line for the daemon's start message.
    pub fn describe(&self) -> String {
        self.offered().join(", ")
    }
}

/// Whether `program` names a file, or one in PATH for a name without `/`.
fn program_exists(program: &str) -> bool {
    if program.contains('/') {
        return Path::new(program).is_file();
    }
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn programs(decl: &[&str]) -> anyhow::Result<Programs> {
        let decl: Vec<String> = decl.iter().map(|s| s.to_string()).collect();
        Programs::new("B", Path::new("/opt/formation"), &decl, None)
    }

    #[test]
    fn declared_programs_are_offered_by_name_and_others_refused_with_the_list() {
        let p = programs(&["paper-py=sh -c 'exec python3 -m formation_agent.paper'"]).unwrap();
        assert_eq!(p.offered(), ["builtin", "paper-py"]);
        assert_eq!(
            p.get(Some("paper-py")).unwrap().command,
            ["sh", "-c", "exec python3 -m formation_agent.paper"]
        );
        assert_eq!(p.get(None).unwrap().command, ["/opt/formation/agent"]);
        assert_eq!(
            p.get(Some("builtin")).unwrap().command,
            ["/opt/formation/agent"]
        );
        let e = p.get(Some("/bin/sh")).unwrap_err();
        assert!(e.contains("does not offer a program `/bin/sh`"), "{e}");
        assert!(e.contains("it offers: builtin, paper-py"), "{e}");
    }

    #[test]
    fn bad_declarations_are_refused() {
        for bad in [
            "noequals",
            "builtin=sh",
            "a b=sh",
            "x=",
            "x=no-such-program-anywhere",
        ] {
            assert!(programs(&[bad]).is_err(), "{bad}");
        }
        assert!(programs(&["x=sh", "x=sh"]).is_err());
    }

    #[test]
    fn a_programs_file_declares_with_environment() {
        let d = std::env::temp_dir().join(format!("programs-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("agents.toml");
        std::fs::write(
            &f,
            "[programs.mine]\ncommand = [\"sh\", \"-c\", \"true\"]\nenv = { K = \"V\" }\n",
        )
        .unwrap();
        let p = Programs::new("B", Path::new("/x"), &[], Some(&f)).unwrap();
        assert_eq!(p.get(Some("mine")).unwrap().env["K"], "V");
        let _ = std::fs::remove_dir_all(d);
    }
}
