//! The per-run tags of [`bus_types::orchestrator_to_host::RunSecrets`]: made by the bridge from the kernel's
//! random source, attached to every zenoh message of the run, checked by the receiver. A message
//! without the run's tag is not acted on: it is counted, and the first of each kind is named on
//! stderr.

use std::io::Read as _;

use bus_types::orchestrator_to_host::RunSecrets;
use zenoh::sample::Sample;

/// 128 random bits as 32 lowercase hex digits.
pub fn random_tag() -> anyhow::Result<String> {
    let mut b = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut b))
        .map_err(|e| anyhow::anyhow!("cannot read /dev/urandom: {e}"))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// A new run's tags.
pub fn new_run() -> anyhow::Result<RunSecrets> {
    Ok(RunSecrets {
        bridge: random_tag()?,
        host: random_tag()?,
        liveliness: random_tag()?,
    })
}

/// Whether `sample` carries `tag` as its attachment (compared in constant time).
pub fn carries(sample: &Sample, tag: &str) -> bool {
    let Some(a) = sample.attachment() else {
        return false;
    };
    let got = a.to_bytes();
    let want = tag.as_bytes();
    got.len() == want.len() && got.iter().zip(want).fold(0u8, |d, (a, b)| d | (a ^ b)) == 0
}

/// Messages a side ignored because they did not carry the run's tag, by kind.
#[derive(Debug, Default)]
pub struct Ignored {
    counts: std::collections::BTreeMap<&'static str, u64>,
}

impl Ignored {
    /// Counts one ignored message of `kind` (say "frame"); the first of a kind is named on
    /// stderr by `who` ("formation-host: simulation `S`").
    pub fn count(&mut self, who: &str, kind: &'static str) {
        let n = self.counts.entry(kind).or_default();
        *n += 1;
        if *n == 1 {
            eprintln!(
                "{who}: ignored a {kind} that is not from this run's peer (it lacks the run's tag); further ones are counted"
            );
        }
    }

    /// "ignored 3 frames, 1 control message ..." or `None` when nothing was ignored.
    pub fn summary(&self) -> Option<String> {
        if self.counts.is_empty() {
            return None;
        }
        let parts: Vec<String> = self
            .counts
            .iter()
            .map(|(k, n)| format!("{n} {k}{}", if *n == 1 { "" } else { "s" }))
            .collect();
        Some(format!(
            "ignored {} not from this run's peer",
            parts.join(", ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tags_are_random_hex_and_well_formed() {
        let a = new_run().unwrap();
        let b = new_run().unwrap();
        assert!(a.well_formed());
        assert_ne!(a.bridge, b.bridge);
        assert_ne!(a.bridge, a.host);
    }

    #[test]
    fn ignored_messages_are_summed_by_kind() {
        let mut i = Ignored::default();
        assert_eq!(i.summary(), None);
        i.count("t", "frame");
        i.count("t", "frame");
        i.count("t", "control message");
        assert_eq!(
            i.summary().unwrap(),
            "ignored 1 control message, 2 frames not from this run's peer"
        );
    }
}
