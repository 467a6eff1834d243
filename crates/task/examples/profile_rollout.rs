//! A fixed workload for profilers (`perf record`, `perf stat`): one scene build and then REPS rollouts of the
//! paper's both-lower-legs action at the default configuration, one thread. Prints the wall time of each phase and
//! the fastest single rollout (the least disturbed by other load, for A/B comparisons of builds).
//!
//! ```text
//! cargo build --release -p task --example profile_rollout
//! perf stat -e instructions:u,cycles:u target/release/examples/profile_rollout 10
//! ```

use std::time::Instant;

use human::Target;
use task::{Action, Scene, SceneSpec, TaskConfig, rollout};

fn main() {
    let reps: u32 = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 10,
        Some(Ok(n)) => n,
        Some(Err(_)) => {
            eprintln!("usage: profile_rollout [REPS]");
            std::process::exit(2)
        }
    };
    let config = TaskConfig::default();
    let t = Instant::now();
    let scene = Scene::build(&config, SceneSpec::new(Target::LowerLegs), 7).expect("scene builds");
    let scene_ms = t.elapsed().as_secs_f64() * 1e3;
    // The paper's both-lower-legs PPO action at the nominal pose (docs/REFERENCE.md 11): a 1.04 m pull.
    let action = Action::new([0.0, 0.476, 0.0, -0.514]).expect("in range");
    let t = Instant::now();
    let mut covered = 0;
    let mut fastest_ms = f64::INFINITY;
    for _ in 0..reps {
        let one = Instant::now();
        covered = rollout(&scene, &action)
            .covered
            .iter()
            .filter(|&&c| c)
            .count();
        fastest_ms = fastest_ms.min(one.elapsed().as_secs_f64() * 1e3);
    }
    let rollout_ms = t.elapsed().as_secs_f64() * 1e3 / reps.max(1) as f64;
    println!(
        "scene {scene_ms:.1} ms ({} drop control steps), rollout {rollout_ms:.1} ms (mean of {reps}), covered {covered}, fastest rollout {fastest_ms:.2} ms",
        scene.drop_steps
    );
}
