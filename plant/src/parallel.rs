//! Robots do not interact within a tick (each body's RK4 step, sanity check and measurement
//! reads only its own state and its leader's, all of the tick's start), so a large run spreads
//! them over threads, with results identical to one thread: every robot's arithmetic is the
//! same whichever thread does it, and results are gathered in robot-id order.
//!
//! The threads are rayon's global pool ([`use_threads`]; rayon's default is one per core, or
//! `RAYON_NUM_THREADS`). Below [`PARALLEL_FROM`] robots everything runs on the calling thread:
//! handing a few robots to other threads costs more than it saves, and a small co-simulation's
//! plant should not wake threads beside its agents.

/// Fewest robots for which a tick's work is spread over threads.
pub const PARALLEL_FROM: usize = 256;

/// Whether a tick of `robots` robots is spread over threads.
pub fn is_parallel(robots: usize) -> bool {
    robots >= PARALLEL_FROM && rayon::current_num_threads() > 1
}

/// Makes the process's pool `threads` threads (`0`: one per core); call it once, before the
/// first tick.
pub fn use_threads(threads: usize) -> Result<(), String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .map_err(|e| format!("cannot start {threads} threads: {e}"))
}

/// The threads a tick of a large run is spread over.
pub fn threads() -> usize {
    rayon::current_num_threads()
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector2;

    use crate::{Friction, Plant, PlantParams, Pose, Slot};

    /// A chain of `n` robots, each at its own pose and friction, run for 200 steps with voltages
    /// that differ per robot, on a pool of `threads` threads.
    fn run(n: u32, threads: usize) -> Vec<[u64; 5]> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut plant = Plant::new(PlantParams::default());
            for id in 0..n {
                let f = 0.1 + 0.8 * f64::from(id % 7) / 7.0;
                let pose = Pose {
                    x: -0.7 * f64::from(id),
                    y: 0.3 * f64::from(id % 5),
                    theta: 0.01 * f64::from(id),
                };
                let friction = Friction {
                    mu1: f,
                    mu2: f / 2.0,
                    mu3: f / 3.0,
                    mu4: f / 4.0,
                };
                let slot = (id > 0).then_some(Slot {
                    leader: id - 1,
                    separation: 2.0,
                    bearing: std::f64::consts::PI,
                });
                plant.add_robot(id, pose, friction, slot);
            }
            assert_eq!(super::is_parallel(plant.ids().len()), threads > 1);
            for k in 0..200 {
                plant.check_states(k).unwrap();
                let t = k as f64 * 0.001;
                plant.step(t, 0.001, |id| {
                    Vector2::new(6.0 + f64::from(id % 11), 5.0 - f64::from(id % 3))
                });
            }
            plant
                .ids()
                .iter()
                .map(|&id| {
                    let s = plant.robot(id).unwrap().body.state;
                    [s.x, s.y, s.theta, s.v, s.w].map(f64::to_bits)
                })
                .collect()
        })
    }

    #[test]
    fn a_large_plant_integrates_to_the_same_bits_on_any_number_of_threads() {
        let one = run(1000, 1);
        assert_eq!(one, run(1000, 2));
        assert_eq!(one, run(1000, 5));
    }
}
