//! PPO on the synthetic contextual bandit of docs/NETWORKS.md §3.6: the tuned preset reaches within 5 % of the
//! known optimum (80) in 5000 rollouts, and training is bit-identical for any thread count and across a resume.

use policy::ppo::{Episodes, OBS_DIM, Ppo, PpoConfig, Preset, StepOutcome};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Contexts s ~ U[-1, 1]^12, optimum a* = 0.7 tanh(M s),
/// r = 60 exp(−‖a−a*‖²/0.18) + 40 exp(−‖a−a*‖²/2) − 20 − 100·[‖a_{0:2} − a_{2:4}‖ > 2] (+ N(0, 3²) noise).
struct Bandit {
    m: [[f32; OBS_DIM]; 4],
    seed: u64,
    noise: bool,
}

impl Bandit {
    fn new(seed: u64, noise: bool) -> Bandit {
        let mut rng = ChaCha8Rng::seed_from_u64(12345);
        // Entries N(0, 1/12), so each (M s)_j has unit-order spread.
        let m = std::array::from_fn(|_| {
            std::array::from_fn(|_| rng.sample::<f32, _>(StandardNormal) / 12f32.sqrt())
        });
        Bandit { m, seed, noise }
    }
    fn optimum(&self, s: &[f32; OBS_DIM]) -> [f32; 4] {
        std::array::from_fn(|j| {
            0.7 * (0..OBS_DIM)
                .map(|i| self.m[j][i] * s[i])
                .sum::<f32>()
                .tanh()
        })
    }
    fn clean_reward(&self, s: &[f32; OBS_DIM], a: &[f32]) -> f64 {
        let opt = self.optimum(s);
        let d2: f64 = (0..4).map(|j| ((a[j] - opt[j]) as f64).powi(2)).sum();
        let g = (((a[0] - a[2]) as f64).powi(2) + ((a[1] - a[3]) as f64).powi(2)).sqrt();
        60.0 * (-d2 / 0.18).exp() + 40.0 * (-d2 / 2.0).exp()
            - 20.0
            - if g > 2.0 { 100.0 } else { 0.0 }
    }
    fn context(&self, index: u64) -> [f32; OBS_DIM] {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index);
        std::array::from_fn(|_| rng.random_range(-1.0f32..1.0))
    }
}

impl Episodes for Bandit {
    type Context = ([f32; OBS_DIM], u64);
    fn reset(&self, index: u64) -> Result<(Self::Context, [f32; OBS_DIM]), String> {
        let s = self.context(index);
        Ok(((s, index), s))
    }
    fn step(&self, (s, index): &Self::Context, a: &[f32]) -> Result<StepOutcome, String> {
        let mut r = self.clean_reward(s, a);
        if self.noise {
            let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ 0xabcdef);
            rng.set_stream(*index);
            r += 3.0 * rng.sample::<f64, _>(StandardNormal);
        }
        Ok(StepOutcome {
            reward: r as f32,
            f1: None,
        })
    }
}

fn deterministic_score(run: &Ppo, bandit: &Bandit) -> f64 {
    let held_out = Bandit::new(999, false);
    let contexts: Vec<[f32; OBS_DIM]> = (0..2000).map(|k| held_out.context(k)).collect();
    let total: f64 = contexts
        .iter()
        .map(|s| bandit.clean_reward(s, &run.actor().mean_action(s).unwrap()))
        .sum();
    total / contexts.len() as f64
}

#[test]
fn tuned_preset_gets_within_five_percent_of_the_bandit_optimum_in_5000_rollouts() {
    let bandit = Bandit::new(7, true);
    let mut run = Ppo::new(PpoConfig::preset(Preset::Tuned), 1, 4).unwrap();
    let zero: f64 = (0..2000)
        .map(|k| bandit.clean_reward(&Bandit::new(999, false).context(k), &[0.0; 4]))
        .sum::<f64>()
        / 2000.0;
    let t0 = std::time::Instant::now();
    while run.rollouts()
        < std::env::var("PPO_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(5000)
    {
        run.iterate(&bandit).unwrap();
    }
    let score = deterministic_score(&run, &bandit);
    let last = run.log().last().unwrap();
    eprintln!(
        "bandit: a = 0 scores {zero:.1}; tuned PPO after {} rollouts scores {score:.2} (optimum 80), std {:.3}, {:.1} s",
        run.rollouts(),
        last.policy_std,
        t0.elapsed().as_secs_f64()
    );
    assert!(score >= 0.95 * 80.0, "score {score}");
    assert!(last.policy_std < 0.5, "the std shrank: {}", last.policy_std);
}

fn small(preset: Preset) -> PpoConfig {
    PpoConfig {
        rollouts_per_iteration: 8,
        epochs: 3,
        ..PpoConfig::preset(preset)
    }
}

#[test]
fn training_is_bit_identical_for_any_thread_count_and_across_a_resume() {
    let bandit = Bandit::new(3, true);
    for preset in [Preset::Paper, Preset::Tuned] {
        let run_in = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut run = Ppo::new(small(preset), 11, 4).unwrap();
                for _ in 0..3 {
                    run.iterate(&bandit).unwrap();
                }
                run.checkpoint().unwrap()
            })
        };
        let one = run_in(1);
        assert_eq!(one, run_in(3), "{preset}: thread count changed the result");
        // Stop after one iteration, write the checkpoint as JSON, read it back, continue.
        let mut first = Ppo::new(small(preset), 11, 4).unwrap();
        first.iterate(&bandit).unwrap();
        let text = serde_json::to_string(&first.checkpoint().unwrap()).unwrap();
        let mut resumed = Ppo::from_checkpoint(serde_json::from_str(&text).unwrap()).unwrap();
        for _ in 0..2 {
            resumed.iterate(&bandit).unwrap();
        }
        // Everything but the informational log (whose f64s serde_json may read back one ulp off) is identical.
        let state = |c: &policy::ppo::Checkpoint| {
            let mut v = serde_json::to_value(c).unwrap();
            v.as_object_mut().unwrap().remove("log");
            v
        };
        let again = resumed.checkpoint().unwrap();
        assert_eq!(state(&one), state(&again), "{preset}: resume diverged");
        assert_eq!(one.log.len(), again.log.len());
        assert_eq!(
            one.log[2], again.log[2],
            "{preset}: the iterations after the resume log the same"
        );
        assert_ne!(
            one,
            run_in_seed(preset, 12, &bandit),
            "{preset}: the seed matters"
        );
    }
}

fn run_in_seed(preset: Preset, seed: u64, bandit: &Bandit) -> policy::ppo::Checkpoint {
    let mut run = Ppo::new(small(preset), seed, 4).unwrap();
    for _ in 0..3 {
        run.iterate(bandit).unwrap();
    }
    run.checkpoint().unwrap()
}

#[test]
fn the_kl_coefficient_follows_the_adaptive_rule_each_iteration() {
    let bandit = Bandit::new(4, true);
    let config = small(Preset::Paper);
    let mut run = Ppo::new(config.clone(), 2, 4).unwrap();
    let mut beta = config.kl_coeff;
    let mut moved = 0;
    for _ in 0..6 {
        let l = run.iterate(&bandit).unwrap().clone();
        // RLlib: ×1.5 if KL > 2·target, ×0.5 if KL < target/2, else unchanged.
        let expected = if l.approx_kl > 2.0 * config.kl_target {
            beta * 1.5
        } else if l.approx_kl < 0.5 * config.kl_target {
            beta * 0.5
        } else {
            beta
        };
        assert_eq!(l.kl_coeff, expected, "{l:?}");
        moved += (expected != beta) as u32;
        beta = expected;
        assert!(l.approx_kl >= 0.0 && l.clip_fraction >= 0.0 && l.clip_fraction <= 1.0);
        assert!(l.mean_f1.is_none(), "the bandit has no F1");
    }
    assert!(moved > 0, "the coefficient adapted at least once");
}
