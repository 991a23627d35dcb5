//! Pairing: the credentials that make a host's daemon obey only the orchestrator it is paired
//! with (docs/hosts.md, "Security").
//!
//! `formation-host pair --host B` makes a certificate authority for this one pairing, signs two
//! certificates with it, one for the orchestrator's bridges (common name
//! [`ORCHESTRATOR_NAME`]) and one for host B's daemon ([`HOST_NAME`]), and forgets the
//! authority's key: no third certificate can ever chain to it, so a peer that completes the
//! mutual TLS handshake holds one of the two. The files go under the pairings directory
//! ([`pairings_dir`]):
//!
//! ```text
//! pairings/B/orchestrator/{ca.pem,cert.pem,key.pem}   stays on the orchestrator's host
//! pairings/B/host/{ca.pem,cert.pem,key.pem}           copied to host B, same path
//! ```
//!
//! Keys are written 0600 in directories 0700, and refused when anyone else may read them (as ssh
//! does).

use std::io::Write as _;
use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _, OpenOptionsExt as _};
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context as _};

/// The common name of the orchestrator's certificate (what the daemon's access control allows).
pub const ORCHESTRATOR_NAME: &str = "formation-orchestrator";
/// The common name of the host's certificate.
pub const HOST_NAME: &str = "formation-host";

/// The environment variable that moves the pairings directory.
pub const PAIRINGS_ENV: &str = "FORMATION_PAIRINGS";

/// Which half of a pairing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The plant's host: the orchestrator's bridges.
    Orchestrator,
    /// The host with the agents: its daemon.
    Host,
}

impl Role {
    fn dir_name(self) -> &'static str {
        match self {
            Role::Orchestrator => "orchestrator",
            Role::Host => "host",
        }
    }
}

/// Flags that locate the pairings.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PairingFlags {
    /// The pairings directory [default: $XDG_CONFIG_HOME/formation/pairings, else
    /// ~/.config/formation/pairings].
    #[arg(long, value_name = "DIR", env = PAIRINGS_ENV)]
    pub pairings: Option<PathBuf>,
}

impl PairingFlags {
    /// The directory these flags name, or the default.
    pub fn dir(&self) -> anyhow::Result<PathBuf> {
        match &self.pairings {
            Some(d) => Ok(d.clone()),
            None => pairings_dir(),
        }
    }
}

/// The default pairings directory.
pub fn pairings_dir() -> anyhow::Result<PathBuf> {
    if let Some(x) = std::env::var_os("XDG_CONFIG_HOME").filter(|x| !x.is_empty()) {
        return Ok(PathBuf::from(x).join("formation/pairings"));
    }
    let home = std::env::var_os("HOME")
        .filter(|h| !h.is_empty())
        .ok_or_else(|| anyhow!("neither XDG_CONFIG_HOME nor HOME is set: give --pairings DIR"))?;
    Ok(PathBuf::from(home).join(".config/formation/pairings"))
}

/// One half of a pairing: the files a zenoh session presents and trusts.
#[derive(Debug, Clone)]
pub struct Credentials {
    /// The pairing's authority certificate (the only one trusted).
    pub ca: PathBuf,
    /// This side's certificate.
    pub cert: PathBuf,
    /// This side's private key.
    pub key: PathBuf,
}

impl Credentials {
    /// The `role` half of the pairing with `host` in `dir`, checked: present, and the key
    /// readable by its owner only.
    pub fn load(dir: &Path, host: &str, role: Role) -> anyhow::Result<Self> {
        let d = dir.join(host).join(role.dir_name());
        let c = Credentials {
            ca: d.join("ca.pem"),
            cert: d.join("cert.pem"),
            key: d.join("key.pem"),
        };
        let how = match role {
            Role::Orchestrator => format!(
                "pair this machine with host {host} first: `formation-host pair --host {host}` (docs/hosts.md, \"Pairing two hosts\")"
            ),
            Role::Host => format!(
                "pair the orchestrator's machine with this host first: there, `formation-host pair --host {host}`, then copy its `{host}/host` folder here as {} (docs/hosts.md, \"Pairing two hosts\")",
                d.display()
            ),
        };
        for f in [&c.ca, &c.cert, &c.key] {
            if !f.is_file() {
                bail!(
                    "no pairing with host {host}: {} is missing; {how}",
                    f.display()
                );
            }
        }
        let meta = std::fs::metadata(&c.key)
            .with_context(|| format!("cannot read {}", c.key.display()))?;
        if meta.mode() & 0o077 != 0 {
            bail!(
                "{} may be read by others (mode {:03o}): `chmod 600 {}`",
                c.key.display(),
                meta.mode() & 0o777,
                c.key.display()
            );
        }
        // SAFETY: geteuid has no preconditions.
        if meta.uid() != unsafe { libc::geteuid() } {
            bail!("{} belongs to another user", c.key.display());
        }
        Ok(c)
    }
}

/// Flags of `pair`.
#[derive(Debug, Clone, clap::Args)]
pub struct PairArgs {
    /// The host to pair with (its `serve --name`).
    #[arg(long, value_name = "NAME", value_parser = crate::keys::check_host_name)]
    pub host: String,
    /// An address (DNS name or IP) the orchestrator reaches the host by, besides localhost,
    /// 127.0.0.1 and ::1: the bridge checks the host's certificate against the address it
    /// connects to, as a browser does. Repeatable.
    #[arg(long, value_name = "NAME_OR_IP")]
    pub address: Vec<String>,
    /// Replace an existing pairing with this host (its old certificates stop working).
    #[arg(long)]
    pub force: bool,
    /// Where the pairings are.
    #[command(flatten)]
    pub pairings: PairingFlags,
}

/// Runs `pair`: writes both halves of a new pairing and says what to copy where.
pub fn pair(args: &PairArgs) -> anyhow::Result<()> {
    let dir = args.pairings.dir()?;
    let at = dir.join(&args.host);
    if at.exists() && !args.force {
        bail!(
            "{} exists: this machine is paired with host {} already (--force replaces the pairing; the old certificates then stop working)",
            at.display(),
            args.host
        );
    }
    let mut names = vec!["localhost".to_string(), "127.0.0.1".into(), "::1".into()];
    for a in &args.address {
        if !names.contains(a) {
            names.push(a.clone());
        }
    }
    let made = make(&args.host, &names)?;
    if at.exists() {
        std::fs::remove_dir_all(&at).with_context(|| format!("cannot remove {}", at.display()))?;
    }
    for (role, cert, key) in [
        (
            Role::Orchestrator,
            &made.orchestrator_cert,
            &made.orchestrator_key,
        ),
        (Role::Host, &made.host_cert, &made.host_key),
    ] {
        let d = at.join(role.dir_name());
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(&d)
            .with_context(|| format!("cannot create {}", d.display()))?;
        write_private(&d.join("ca.pem"), &made.ca_cert)?;
        write_private(&d.join("cert.pem"), cert)?;
        write_private(&d.join("key.pem"), key)?;
    }
    let host = &args.host;
    println!(
        "Paired with host {host} (certificates valid for: {}).\n\
         The orchestrator's half stays here: {}\n\
         Copy the host's half to host {host}, to the same path there, for instance:\n\
         \x20 ssh {host} mkdir -p -m 700 {rel}\n\
         \x20 scp -rp {} {host}:{rel}/\n\
         Then on host {host}: formation-host serve --name {host} --listen tls/0.0.0.0:7447\n\
         (On one machine both halves are in place already.)",
        names.join(", "),
        at.join("orchestrator").display(),
        at.join("host").display(),
        rel = relative_to_home(&at).display(),
    );
    Ok(())
}

/// `path` relative to $HOME when it is inside it (for the `ssh`/`scp` lines).
fn relative_to_home(path: &Path) -> PathBuf {
    std::env::var_os("HOME")
        .and_then(|h| path.strip_prefix(h).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf())
}

/// Writes `text` to `path`, readable by its owner only.
fn write_private(path: &Path, text: &str) -> anyhow::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    f.write_all(text.as_bytes())
        .and_then(|()| f.sync_all())
        .with_context(|| format!("cannot write {}", path.display()))
}

/// A new pairing's PEM files.
pub struct Made {
    /// The authority's certificate.
    pub ca_cert: String,
    /// The orchestrator's certificate.
    pub orchestrator_cert: String,
    /// Its key.
    pub orchestrator_key: String,
    /// The host's certificate.
    pub host_cert: String,
    /// Its key.
    pub host_key: String,
}

/// Makes a pairing with `host`: an authority used once, and its two certificates; the host's
/// is valid for the addresses `names`.
pub fn make(host: &str, names: &[String]) -> anyhow::Result<Made> {
    use rcgen::{
        BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, KeyPair,
        KeyUsagePurpose,
    };
    let err = |e: rcgen::Error| anyhow!("cannot make the pairing's certificates: {e}");
    let now = time::OffsetDateTime::now_utc();
    let validity = |p: &mut CertificateParams| {
        p.not_before = now - time::Duration::days(1);
        p.not_after = now + time::Duration::days(3650);
    };
    let ca_key = KeyPair::generate().map_err(err)?;
    let mut ca = CertificateParams::new(Vec::<String>::new()).map_err(err)?;
    ca.distinguished_name.push(
        DnType::CommonName,
        format!("formation pairing with host {host}"),
    );
    ca.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca.key_usages = vec![KeyUsagePurpose::KeyCertSign, KeyUsagePurpose::CrlSign];
    validity(&mut ca);
    let ca_cert = ca.self_signed(&ca_key).map_err(err)?;
    let issuer = rcgen::Issuer::new(ca, ca_key);
    let leaf = |cn: &str, sans: Vec<String>| -> anyhow::Result<(String, String)> {
        let key = KeyPair::generate().map_err(err)?;
        let mut p = CertificateParams::new(sans).map_err(err)?;
        p.distinguished_name.push(DnType::CommonName, cn);
        p.key_usages = vec![KeyUsagePurpose::DigitalSignature];
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        validity(&mut p);
        let cert = p.signed_by(&key, &issuer).map_err(err)?;
        Ok((cert.pem(), key.serialize_pem()))
    };
    let (orchestrator_cert, orchestrator_key) = leaf(ORCHESTRATOR_NAME, Vec::new())?;
    let (host_cert, host_key) = leaf(HOST_NAME, names.to_vec())?;
    // The authority's key is dropped here: nothing else can ever be signed for this pairing.
    Ok(Made {
        ca_cert: ca_cert.pem(),
        orchestrator_cert,
        orchestrator_key,
        host_cert,
        host_key,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("pairing-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_pairing_writes_both_halves_private_and_loads_them() {
        let d = scratch("both");
        let args = PairArgs {
            host: "B".into(),
            address: vec!["10.0.0.7".into()],
            force: false,
            pairings: PairingFlags {
                pairings: Some(d.clone()),
            },
        };
        pair(&args).unwrap();
        for role in [Role::Orchestrator, Role::Host] {
            let c = Credentials::load(&d, "B", role).unwrap();
            let mode = std::fs::metadata(&c.key).unwrap().mode() & 0o777;
            assert_eq!(mode, 0o600);
            let dir_mode = std::fs::metadata(c.key.parent().unwrap()).unwrap().mode() & 0o777;
            assert_eq!(dir_mode, 0o700);
        }
        let e = pair(&args).unwrap_err().to_string();
        assert!(e.contains("paired with host B already"), "{e}");
        pair(&PairArgs {
            force: true,
            ..args.clone()
        })
        .unwrap();
        let _ = std::fs::remove_dir_all(d);
    }

    #[test]
    fn missing_or_readable_credentials_are_refused_saying_how_to_pair() {
        let d = scratch("missing");
        let e = Credentials::load(&d, "B", Role::Orchestrator)
            .unwrap_err()
            .to_string();
        assert!(e.contains("formation-host pair --host B"), "{e}");
        let args = PairArgs {
            host: "B".into(),
            address: vec![],
            force: false,
            pairings: PairingFlags {
                pairings: Some(d.clone()),
            },
        };
        pair(&args).unwrap();
        let key = d.join("B/host/key.pem");
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = Credentials::load(&d, "B", Role::Host)
            .unwrap_err()
            .to_string();
        assert!(e.contains("chmod 600"), "{e}");
        let _ = std::fs::remove_dir_all(d);
    }
}
