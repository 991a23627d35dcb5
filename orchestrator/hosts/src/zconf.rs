//! The zenoh configuration of a bridge or a daemon: always mutual TLS 1.3 with the pairing's two
//! certificates ([`crate::pairing`]), and on the daemon zenoh's access control, set over either a
//! loopback default built from one endpoint or the user's own zenoh config file (its mode,
//! endpoints, scouting, buffers and the rest stay as the file says; see
//! <https://zenoh.io/docs/manual/configuration/>).
//!
//! The default never scouts: multicast scouting and gossip are off, so nothing is announced to
//! or looked for on the network; the session talks only to the endpoint it is given (`--listen`
//! on the host with the agents, `--connect` on the plant's host). Both default to
//! [`DEFAULT_ENDPOINT`], the loopback interface. Every endpoint must be `tls/` (TLS over TCP)
//! or `quic/` (QUIC, TLS 1.3 inside): loopback is no safer than the network (any local user can
//! connect to it). The `tls/` link is zenoh's, patched in this workspace
//! (`orchestrator/hosts/vendor/zenoh-link-tls`): in zenoh 1.10 it read and wrote one rustls
//! session from two tasks at once (eclipse-zenoh/zenoh#2557), which under the lockstep's
//! two-way traffic closed the link within seconds ("TX task failed: handshake not complete").
//! `quic/` costs about twice as much per hop here (BENCHMARKS.md).
//!
//! The daemon's access control ([`access_control`]) denies by default and lets the orchestrator's
//! certificate ([`crate::pairing::ORCHESTRATOR_NAME`]) only put requests, frames, shares and
//! control, and subscribe to reports, commands and shares; nobody but the daemon itself may put
//! hellos, commands or shares. The bridge connects to the daemon only, and checks that the
//! daemon's certificate chains to the pairing and names the address it connected to.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context as _};

use crate::pairing::{Credentials, ORCHESTRATOR_NAME};

/// The endpoint the default configuration listens on (daemon) or connects to (bridge):
/// loopback TLS, port 7447 (zenoh's own default port).
pub const DEFAULT_ENDPOINT: &str = "tls/127.0.0.1:7447";

/// Largest zenoh message either side takes, in bytes: an [`bus_types::orchestrator_to_host::Open`] of the
/// largest scenario, with room.
pub const MAX_MESSAGE_BYTES: usize = 2 * bus_types::orchestrator_to_host::MAX_OPEN_BYTES;

/// How long a silent zenoh peer is kept, in ms (see [`secure`]).
pub const LEASE_MS: u64 = 2000;

/// Flags that choose the zenoh configuration.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ZenohFlags {
    /// A zenoh configuration file (JSON5), for its mode, endpoints, scouting and buffers (see
    /// zenoh's DEFAULT_CONFIG.json5); TLS certificates and access control are set over it from
    /// the pairing. Without it: a peer that scouts nothing and only listens on (daemon) or
    /// connects to (bridge) the one endpoint given.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["listen", "connect"])]
    pub zenoh_config: Option<PathBuf>,
    /// The zenoh endpoint to listen on, e.g. tls/0.0.0.0:7447 (tls/ or quic/ only) [default:
    /// tls/127.0.0.1:7447 for `serve`, none for `bridge`].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// The zenoh endpoint to connect to, e.g. tls/192.168.1.20:7447 (tls/ or quic/ only)
    /// [default: tls/127.0.0.1:7447 for `bridge`, none for `serve`].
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
    /// The configuration these flags describe, secured with `creds` (of host `host`'s pairing).
    pub fn config(
        &self,
        side: Side,
        host: &str,
        creds: &Credentials,
    ) -> anyhow::Result<zenoh::Config> {
        let mut c = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| anyhow!("{e}"))
                .with_context(|| {
                    format!("cannot read the zenoh configuration {}", path.display())
                })?,
            None => {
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
                loopback_safe(listen, connect)?
            }
        };
        // The bridge connects to its daemon and nothing else: it never listens (a zenoh file
        // without `listen` would listen on tcp/[::]:0, every interface, unauthenticated).
        if side == Side::Bridge {
            set(&mut c, "listen/endpoints", "[]")?;
        }
        let which = match side {
            Side::Daemon => "listen/endpoints",
            Side::Bridge => "connect/endpoints",
        };
        for e in endpoints(&c, "listen/endpoints")?
            .into_iter()
            .chain(endpoints(&c, "connect/endpoints")?)
        {
            if !e.starts_with("tls/") && !e.starts_with("quic/") {
                let tls = e
                    .split_once('/')
                    .map_or(e.clone(), |(_, a)| format!("tls/{a}"));
                bail!(
                    "zenoh endpoint {e}: the link between hosts is mutual TLS only (say {tls}, or quic/), with the certificates of the pairing with host {host}"
                );
            }
        }
        if endpoints(&c, which)?.is_empty() {
            bail!("the zenoh configuration has no {which}");
        }
        secure(&mut c, side, host, creds)?;
        Ok(c)
    }
}

/// The endpoints listed under `key` (`listen/endpoints` or `connect/endpoints`), whatever the
/// mode they are given for.
fn endpoints(c: &zenoh::Config, key: &str) -> anyhow::Result<Vec<String>> {
    let json = c
        .get_json(key)
        .map_err(|e| anyhow!("zenoh configuration {key}: {e}"))?;
    let v: serde_json::Value = serde_json::from_str(&json)?;
    let mut out = Vec::new();
    let mut take = |v: &serde_json::Value| {
        if let Some(a) = v.as_array() {
            out.extend(a.iter().filter_map(|e| e.as_str().map(str::to_string)));
        }
    };
    match &v {
        serde_json::Value::Object(by_mode) => by_mode.values().for_each(&mut take),
        other => take(other),
    }
    Ok(out)
}

fn set(c: &mut zenoh::Config, key: &str, value: &str) -> anyhow::Result<()> {
    c.insert_json5(key, value)
        .map_err(|e| anyhow!("zenoh configuration {key} = {value}: {e}"))
}

/// Sets mutual TLS with `creds` and, on the daemon, the access control.
fn secure(
    c: &mut zenoh::Config,
    side: Side,
    host: &str,
    creds: &Credentials,
) -> anyhow::Result<()> {
    let path = |p: &std::path::Path| serde_json::to_string(&p.display().to_string());
    set(
        c,
        "transport/link/tls/root_ca_certificate",
        &path(&creds.ca)?,
    )?;
    set(c, "transport/link/tls/enable_mtls", "true")?;
    set(c, "transport/link/tls/verify_name_on_connect", "true")?;
    let (key, cert) = match side {
        Side::Daemon => ("listen_private_key", "listen_certificate"),
        Side::Bridge => ("connect_private_key", "connect_certificate"),
    };
    set(c, &format!("transport/link/tls/{key}"), &path(&creds.key)?)?;
    set(
        c,
        &format!("transport/link/tls/{cert}"),
        &path(&creds.cert)?,
    )?;
    set(
        c,
        "transport/link/rx/max_message_size",
        &MAX_MESSAGE_BYTES.to_string(),
    )?;
    // A host that crashed or lost its cable (or any peer over QUIC, which runs over UDP)
    // closes nothing, and is noticed by its silence. A lease of LEASE_MS (keep-alives every quarter of it)
    // ends a run whose other side died within about that, instead of zenoh's 10 s.
    set(c, "transport/link/tx/lease", &LEASE_MS.to_string())?;
    if side == Side::Daemon {
        set(c, "access_control", &access_control(host).to_string())?;
    }
    Ok(())
}

/// The daemon's access control for host `host`: deny by default; the orchestrator's certificate
/// may send what a bridge sends and hear what a daemon sends, nothing else.
pub fn access_control(host: &str) -> serde_json::Value {
    let k = crate::keys::Patterns::new(host);
    let rule = |id: &str, messages: &[&str], flow: &str, keys: Vec<String>| {
        serde_json::json!({
            "id": id, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": keys,
        })
    };
    let rules = vec![
        rule("bridge-puts", &["put"], "ingress", k.bridge_puts()),
        rule(
            "bridge-subscribes",
            &["declare_subscriber"],
            "ingress",
            k.daemon_puts(),
        ),
        rule(
            "bridge-liveliness",
            &["liveliness_token"],
            "ingress",
            vec![k.bridge_tokens()],
        ),
        rule(
            "bridge-watches",
            &["declare_liveliness_subscriber", "liveliness_query"],
            "ingress",
            vec![k.daemon_token()],
        ),
        rule("daemon-puts", &["put"], "egress", k.daemon_puts()),
        rule(
            "daemon-subscribes",
            &["declare_subscriber"],
            "egress",
            k.bridge_puts(),
        ),
        rule(
            "daemon-liveliness",
            &["liveliness_token", "reply"],
            "egress",
            vec![k.daemon_token()],
        ),
        rule(
            "daemon-watches",
            &["declare_liveliness_subscriber"],
            "egress",
            vec![k.bridge_tokens()],
        ),
    ];
    let ids: Vec<serde_json::Value> = rules.iter().map(|r| r["id"].clone()).collect();
    serde_json::json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [{ "id": "orchestrator", "cert_common_names": [ORCHESTRATOR_NAME] }],
        "policies": [{ "rules": ids, "subjects": ["orchestrator"] }],
    })
}

/// A peer configuration that scouts nothing, listening on `listen` and connecting to `connect`.
pub fn loopback_safe(listen: Option<&str>, connect: Option<&str>) -> anyhow::Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let endpoints = |e: Option<&str>| -> anyhow::Result<String> {
        Ok(serde_json::to_string(&e.into_iter().collect::<Vec<_>>())?)
    };
    set(&mut c, "mode", r#""peer""#)?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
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

    fn creds(test: &str) -> (PathBuf, Credentials) {
        let d = std::env::temp_dir().join(format!("zconf-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        crate::pairing::pair(&crate::pairing::PairArgs {
            host: "B".into(),
            address: vec![],
            force: false,
            pairings: crate::pairing::PairingFlags {
                pairings: Some(d.clone()),
            },
        })
        .unwrap();
        let c = Credentials::load(&d, "B", crate::pairing::Role::Host).unwrap();
        (d, c)
    }

    #[test]
    fn the_default_is_tls_on_loopback_scouts_nothing_and_controls_access() {
        let (d, creds) = creds("default");
        let c = ZenohFlags::default()
            .config(Side::Daemon, "B", &creds)
            .unwrap();
        let json = format!("{c}");
        assert!(json.contains("tls/127.0.0.1:7447"), "{json}");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(
            c.get_json("transport/link/tls/enable_mtls").unwrap(),
            "true"
        );
        assert_eq!(c.get_json("access_control/enabled").unwrap(), "true");
        assert_eq!(
            c.get_json("access_control/default_permission").unwrap(),
            r#""deny""#
        );
        let _ = std::fs::remove_dir_all(d);
    }

    #[test]
    fn plain_tcp_is_refused_and_a_users_file_is_kept_but_secured() {
        let (d, creds) = creds("file");
        let flags = ZenohFlags {
            listen: Some("tcp/0.0.0.0:7447".into()),
            ..ZenohFlags::default()
        };
        let e = flags
            .config(Side::Daemon, "B", &creds)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("mutual TLS only (say tls/0.0.0.0:7447, or quic/)"),
            "{e}"
        );
        let f = d.join("z.json5");
        std::fs::write(
            &f,
            r#"{ mode: "peer", connect: { endpoints: ["quic/10.1.2.3:7000"] }, scouting: { multicast: { enabled: false } } }"#,
        )
        .unwrap();
        let flags = ZenohFlags {
            zenoh_config: Some(f.clone()),
            ..ZenohFlags::default()
        };
        let c = flags.config(Side::Bridge, "B", &creds).unwrap();
        assert!(c
            .get_json("connect/endpoints")
            .unwrap()
            .contains("10.1.2.3:7000"));
        assert_eq!(
            c.get_json("transport/link/tls/enable_mtls").unwrap(),
            "true"
        );
        std::fs::write(
            &f,
            r#"{ mode: "peer", connect: { endpoints: ["tcp/10.1.2.3:7000"] } }"#,
        )
        .unwrap();
        assert!(flags.config(Side::Bridge, "B", &creds).is_err());
        let _ = std::fs::remove_dir_all(d);
    }
}
