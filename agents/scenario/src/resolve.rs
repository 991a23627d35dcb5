//! Resolving a scenario: the defaults that are generated rather than written (friction, law
//! names) filled in, so that the resolved file reproduces the run exactly.

use plant::Friction;

use crate::control::ControllerSpec;
use crate::model::Scenario;

impl Scenario {
    /// Fills in what defaults to generated values: friction and controller names; and gives
    /// each member of a group with a program of its own that program as its `agent`.
    pub fn resolved(mut self) -> Self {
        let seed = self.friction_seed;
        for g in &self.groups {
            let Some(a) = &g.agent else { continue };
            for r in self.robots.iter_mut().filter(|r| g.robots.contains(&r.id)) {
                r.agent.get_or_insert_with(|| a.clone());
            }
        }
        for r in &mut self.robots {
            r.friction
                .get_or_insert_with(|| generated_friction(seed, r.id));
            r.controller
                .get_or_insert_with(|| ControllerSpec::named(crate::laws::LAWS[0].name));
        }
        self.robots.sort_by_key(|r| r.id);
        self
    }
}

/// The friction of a robot without a `friction` table: `mu1..mu4` uniform on `[0, 1)`, drawn
/// from SplitMix64 seeded with `seed ^ (id * 0x9E37_79B9_7F4A_7C15)` (docs/model.md §1).
///
/// SplitMix64 (Steele, Lea, Flood 2014) is written out here rather than taken from a crate so
/// that the draw can never change under a dependency upgrade: a scenario reproduces forever.
pub fn generated_friction(seed: u64, id: u32) -> Friction {
    let mut state = seed ^ (id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    };
    Friction {
        mu1: next(),
        mu2: next(),
        mu3: next(),
        mu4: next(),
    }
}
