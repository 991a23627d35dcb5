//! `formation-host ping` / `pong` (hidden): the cost of one zenoh hop between two processes, the
//! unit of a remote robot's tick (BENCHMARKS.md, "Robots on other hosts"). `pong` echoes every
//! sample on `formation/ping/a` back on `formation/ping/b`; `ping` sends `--count` samples of
//! `--bytes` bytes one at a time and prints the round-trip percentiles.

use std::time::{Duration, Instant};

use zenoh::Wait as _;

use crate::pairing::{Credentials, PairingFlags, Role};
use crate::zconf::{lockstep_publisher, zerr, Side, ZenohFlags};

impl PingArgs {
    /// The secured configuration of one end; `pong` drops the daemon's access control, which
    /// knows only the simulation keys.
    fn config(&self, side: Side) -> anyhow::Result<zenoh::Config> {
        if self.unsecured {
            let (l, c) = match side {
                Side::Daemon => (self.zenoh.listen.as_deref(), None),
                Side::Bridge => (None, self.zenoh.connect.as_deref()),
            };
            return crate::zconf::loopback_safe(l, c);
        }
        let role = match side {
            Side::Daemon => Role::Host,
            Side::Bridge => Role::Orchestrator,
        };
        let creds = Credentials::load(&self.pairing.dir()?, &self.host, role)?;
        let mut c = self.zenoh.config(side, &self.host, &creds)?;
        c.insert_json5("access_control/enabled", "false")
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(c)
    }
}

/// Flags of `ping` and `pong`.
#[derive(Debug, Clone, clap::Args)]
pub struct PingArgs {
    /// zenoh configuration (`pong` listens, `ping` connects), over the TLS of the pairing with
    /// `--host`.
    #[command(flatten)]
    pub zenoh: ZenohFlags,
    /// The host whose pairing secures the hop (`ping` presents its orchestrator half, `pong`
    /// its host half).
    #[arg(long, value_name = "NAME", default_value = "B")]
    pub host: String,
    /// Where the pairing's credentials are.
    #[command(flatten)]
    pub pairing: PairingFlags,
    /// Round trips to time (`ping`).
    #[arg(long, default_value_t = 5000)]
    pub count: usize,
    /// Payload size in bytes (`ping`): 5144 is a measurement frame, 120 a command.
    #[arg(long, default_value_t = 5144)]
    pub bytes: usize,
    /// Measure zenoh's link as it is, without the pairing's security (any endpoint: tcp/ for the
    /// unsecured baseline of BENCHMARKS.md). This tool runs nothing and opens no simulation.
    #[arg(long)]
    pub unsecured: bool,
}

/// Echoes until killed.
pub fn pong(args: &PingArgs) -> anyhow::Result<()> {
    let z = zenoh::open(args.config(Side::Daemon)?)
        .wait()
        .map_err(zerr)?;
    let back = lockstep_publisher(&z, "formation/ping/b".to_string())?;
    let sub = z
        .declare_subscriber("formation/ping/a")
        .wait()
        .map_err(zerr)?;
    while let Ok(s) = sub.recv() {
        back.put(s.payload().clone()).wait().map_err(zerr)?;
    }
    Ok(())
}

/// Times `count` round trips through a `pong`.
pub fn ping(args: &PingArgs) -> anyhow::Result<()> {
    let z = zenoh::open(args.config(Side::Bridge)?)
        .wait()
        .map_err(zerr)?;
    let out = lockstep_publisher(&z, "formation/ping/a".to_string())?;
    let sub = z
        .declare_subscriber("formation/ping/b")
        .wait()
        .map_err(zerr)?;
    let payload = vec![0u8; args.bytes];
    // Until the pong answers.
    loop {
        out.put(payload.clone()).wait().map_err(zerr)?;
        if sub
            .recv_timeout(Duration::from_millis(200))
            .map_err(zerr)?
            .is_some()
        {
            break;
        }
    }
    while sub.try_recv().map_err(zerr)?.is_some() {}
    let mut rtt: Vec<f64> = Vec::with_capacity(args.count);
    for _ in 0..args.count {
        let t0 = Instant::now();
        out.put(payload.clone()).wait().map_err(zerr)?;
        sub.recv().map_err(zerr)?;
        rtt.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    rtt.sort_by(f64::total_cmp);
    let p = |q: f64| rtt[((rtt.len() - 1) as f64 * q) as usize];
    println!(
        "{} round trips of {} bytes: p50 {:.1} us, p90 {:.1} us, p99 {:.1} us, max {:.1} us (one hop ~ p50 / 2)",
        rtt.len(),
        args.bytes,
        p(0.5),
        p(0.9),
        p(0.99),
        p(1.0)
    );
    Ok(())
}
