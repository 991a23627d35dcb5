//! The zenoh configuration of a bridge or a daemon: the user's own zenoh config file taken as it
//! is (endpoints, TLS, authentication are zenoh's, see
//! <https://zenoh.io/docs/manual/configuration/>), or a loopback-safe default built from one
//! endpoint.
//!
//! The default never scouts: multicast scouting is off, so nothing is announced to or looked for
//! on the network; the session talks only to the endpoint it is given (`--listen` on the host
//! with the agents, `--connect` on the plant's host). Both default to
//! [`DEFAULT_ENDPOINT`], the loopback interface.

use std::path::PathBuf;

use anyhow::{anyhow, Context as _};

/// The endpoint the default configuration listens on (daemon) or connects to (bridge):
/// loopback TCP, port 7447 (zenoh's own default port).
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Flags that choose the zenoh configuration.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ZenohFlags {
    /// A zenoh configuration file (JSON5), used as it is: its mode, endpoints, scouting, TLS and
    /// authentication (see zenoh's DEFAULT_CONFIG.json5). Without it: a peer that scouts
    /// nothing and only listens on (daemon) or connects to (bridge) the one endpoint given.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["listen", "connect"])]
    pub zenoh_config: Option<PathBuf>,
    /// The zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 [default: tcp/127.0.0.1:7447 for
    /// `serve`, none for `bridge`].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// The zenoh endpoint to connect to, e.g. tcp/192.168.1.20:7447 [default:
    /// tcp/127.0.0.1:7447 for `bridge`, none for `serve`].
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Option<String>,
}

/// Which side of the link a process is, for the default endpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The daemon: listens.
    Daemon,
    /// The bridge: connects.
    Bridge,
}

impl ZenohFlags {
    /// The configuration these flags describe.
    pub fn config(&self, side: Side) -> anyhow::Result<zenoh::Config> {
        if let Some(path) = &self.zenoh_config {
            return zenoh::Config::from_file(path)
                .map_err(|e| anyhow!("{e}"))
                .with_context(|| {
                    format!("cannot read the zenoh configuration {}", path.display())
                });
        }
        let (listen, connect) = match side {
            Side::Daemon => (
                Some(self.listen.as_deref().unwrap_or(DEFAULT_ENDPOINT)),
                self.connect.as_deref(),
            ),
            Side::Bridge => (
                self.listen.as_deref(),
                Some(self.connect.as_deref().unwrap_or(DEFAULT_ENDPOINT)),
            ),
        };
        loopback_safe(listen, connect)
    }
}

/// A peer configuration that scouts nothing, listening on `listen` and connecting to `connect`.
pub fn loopback_safe(listen: Option<&str>, connect: Option<&str>) -> anyhow::Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let endpoints = |e: Option<&str>| -> anyhow::Result<String> {
        Ok(serde_json::to_string(&e.into_iter().collect::<Vec<_>>())?)
    };
    let set = |c: &mut zenoh::Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| anyhow!("zenoh configuration {key} = {value}: {e}"))
    };
    set(&mut c, "mode", r#""peer""#)?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "listen/endpoints", &endpoints(listen)?)?;
    set(&mut c, "connect/endpoints", &endpoints(connect)?)?;
    // A bridge that starts before its daemon keeps trying to connect instead of failing.
    set(&mut c, "connect/timeout_ms", "-1")?;
    Ok(c)
}

/// A zenoh error as this crate reports it.
pub fn zerr(e: zenoh::Error) -> anyhow::Error {
    anyhow::anyhow!("zenoh: {e}")
}

/// A publisher of lockstep messages (frames, commands, shares): express, so zenoh sends each
/// at once instead of batching it, and blocking when zenoh's queue is full, because a frame or
/// command dropped (zenoh's default) would stall the lockstep until the tick timeout.
pub fn lockstep_publisher(
    session: &zenoh::Session,
    key: String,
) -> anyhow::Result<zenoh::pubsub::Publisher<'static>> {
    use zenoh::Wait as _;
    session
        .declare_publisher(key)
        .express(true)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(zerr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_scouts_nothing_and_uses_loopback() {
        let c = ZenohFlags::default().config(Side::Bridge).unwrap();
        let json = format!("{c}");
        assert!(json.contains("127.0.0.1:7447"), "{json}");
        let multicast = c.get_json("scouting/multicast/enabled").unwrap();
        assert_eq!(multicast, "false");
    }

    #[test]
    fn a_users_file_is_taken_as_it_is() {
        let dir = std::env::temp_dir().join(format!("zconf-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("z.json5");
        std::fs::write(
            &f,
            r#"{ mode: "peer", connect: { endpoints: ["tcp/10.1.2.3:7000"] }, scouting: { multicast: { enabled: false } } }"#,
        )
        .unwrap();
        let flags = ZenohFlags {
            zenoh_config: Some(f),
            ..ZenohFlags::default()
        };
        let c = flags.config(Side::Bridge).unwrap();
        assert!(c
            .get_json("connect/endpoints")
            .unwrap()
            .contains("10.1.2.3:7000"));
        let _ = std::fs::remove_dir_all(dir);
    }
}
