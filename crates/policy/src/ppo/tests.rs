//! Tests of the PPO modules: the hand-derived gradients against candle autograd, the Gaussian maths, and
//! bit-identical checkpoint resumption.

use candle_core::{Device, Tensor};

use super::config::*;
use super::gaussian::*;
use super::loss::*;
use super::network::*;
use super::stats::*;
use super::trainer::*;

#[test]
fn clipped_surrogate_matches_a_hand_worked_example() {
    // ε = 0.3. Positive advantage: the ratio is capped at 1.3 (1.5 → 1.3·2 = 2.6); below 1 it is not.
    assert!((clipped_surrogate(1.5, 2.0, 0.3) - 2.6).abs() < 1e-12);
    assert!((clipped_surrogate(0.5, 2.0, 0.3) - 1.0).abs() < 1e-12);
    // Negative advantage: the pessimistic bound keeps the large ratio (1.5·−2 = −3), caps the small at 0.7.
    assert!((clipped_surrogate(1.5, -2.0, 0.3) + 3.0).abs() < 1e-12);
    assert!((clipped_surrogate(0.5, -2.0, 0.3) + 1.4).abs() < 1e-12);
    assert!((clipped_surrogate(1.1, -2.0, 0.3) + 2.2).abs() < 1e-12);
}

#[test]
fn the_tensor_loss_equals_the_hand_worked_surrogate_and_value_terms() {
    // Two samples with hand-chosen old log-probs so the ratios are exactly e^{0.4} and e^{−0.5}.
    let cfg = PpoConfig {
        kl_coeff: 0.0,
        value_clip: Some(10.0),
        ..PpoConfig::preset(Preset::Paper)
    };
    let actor = Actor::new(
        &mut seeded(1, INIT_SALT, 0),
        4,
        LogStd::Free,
        0.0,
        Squash::Clip,
    )
    .unwrap();
    let critic = Tower::new(&mut seeded(1, INIT_SALT, 1), 1, 0.01, &[0.0]).unwrap();
    let obs = [[0.1f32; OBS_DIM], [-0.2f32; OBS_DIM]];
    let x = obs_tensor(&obs).unwrap();
    let (mu, ls) = actor.forward(&x).unwrap();
    let u = Tensor::new(
        &[[0.3f32, -0.2, 0.1, 0.0], [0.5, 0.5, -0.5, 0.2]],
        &Device::Cpu,
    )
    .unwrap();
    let logp = log_prob_tensor(&u, &mu, &ls)
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    let shifts = [-0.4f32, 0.5];
    let logp_old = Tensor::new(&[logp[0] + shifts[0], logp[1] + shifts[1]], &Device::Cpu).unwrap();
    let adv = Tensor::new(&[1.5f32, 1.0], &Device::Cpu).unwrap();
    let v_old = Tensor::new(&[-20.0f32, 0.0], &Device::Cpu).unwrap();
    let target = Tensor::new(&[30.0f32, -4.0], &Device::Cpu).unwrap();
    let mb = Minibatch {
        x: &x,
        u: &u,
        logp_old: &logp_old,
        mu_old: &mu,
        ls_old: &ls,
        adv: &adv,
        v_old: &v_old,
        target: &target,
    };
    let terms = ppo_loss(&actor, &critic, &mb, &cfg, 0.0).unwrap();
    let v = critic
        .forward(&x)
        .unwrap()
        .squeeze(1)
        .unwrap()
        .to_vec1::<f32>()
        .unwrap();
    // ρ0 = e^0.4 = 1.4918 > 1.3 → clipped to 1.3·1.5 = 1.95; ρ1 = e^−0.5 = 0.6065 → unclipped 0.6065·1.
    let surrogate = (1.3 * 1.5 + (-0.5f64).exp()) / 2.0;
    // Sample 0: V_old = −20, V ≈ 0, clip 10 → V_clipped = −10 and (−10 − 30)² = 1600 beats (V − 30)² ≈ 900.
    let vl = (value_loss(v[0] as f64, -20.0, 30.0, Some(10.0))
        + value_loss(v[1] as f64, 0.0, -4.0, Some(10.0)))
        / 2.0;
    assert!((value_loss(v[0] as f64, -20.0, 30.0, Some(10.0)) - 1600.0).abs() < 1e-9);
    let expected = -surrogate + vl;
    assert!((terms.value.to_scalar::<f32>().unwrap() as f64 - vl).abs() < 1e-3);
    let got = terms.total.to_scalar::<f32>().unwrap() as f64;
    assert!((got - expected).abs() < 1e-4, "{got} vs {expected}");
    assert_eq!(
        terms.clipped.to_scalar::<f32>().unwrap(),
        1.0,
        "both ratios leave [0.7, 1.3]"
    );
}

#[test]
fn hand_derived_head_gradients_equal_candle_autograd_of_the_tensor_loss() {
    // The pull's 4 components and the two-pulls space's 8, with and without the entropy bonus.
    for (preset, kl_coeff, dim, entropy_coeff) in [
        (Preset::Paper, 0.7, 4, 0.0),
        (Preset::Tuned, 0.2, 4, 0.0),
        (Preset::Paper, 0.7, 8, 0.0),
        (Preset::Tuned, 0.2, 8, 0.0),
        (Preset::Paper, 0.7, 4, 0.3),
        (Preset::Tuned, 0.2, 8, 0.05),
    ] {
        let cfg = PpoConfig {
            value_clip: Some(0.5),
            entropy_coeff,
            ..PpoConfig::preset(preset)
        };
        let mut rng = seeded(5, INIT_SALT, 0);
        let actor =
            Actor::new(&mut rng, dim, cfg.log_std, cfg.initial_log_std, cfg.squash).unwrap();
        let critic = Tower::new(&mut rng, 1, 1.0, &[0.3]).unwrap();
        let obs: Vec<[f32; OBS_DIM]> = (0..4)
            .map(|i| std::array::from_fn(|j| ((i * 7 + j) as f32 * 0.37).sin()))
            .collect();
        let d = actor.distribution(&obs).unwrap();
        // Old policies shifted so ratios land inside and outside the clip range, the KL is non-zero, and the value
        // clip is active for some samples. Only the first 4 components are shifted, so a wider actor's ratios are
        // the 4-wide ones; its other components still enter the log-density of u.
        let shift = |j: usize| if j < 4 { 1.0f32 } else { 0.0 };
        let samples: Vec<Sample> = (0..4)
            .map(|i| {
                let mu_old: Vec<f32> = (0..dim)
                    .map(|j| d[i].0[j] + shift(j) * 0.3 * ((i + j) as f32).cos())
                    .collect();
                let ls_old: Vec<f32> = (0..dim)
                    .map(|j| d[i].1[j] + shift(j) * (-0.2 + 0.1 * j as f32))
                    .collect();
                let u: Vec<f32> = (0..dim)
                    .map(|j| mu_old[j] + 0.5 * ((3 * i + j) as f32).sin())
                    .collect();
                let wide = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
                Sample {
                    logp_old: gaussian_log_prob(&wide(&u), &wide(&mu_old), &wide(&ls_old)),
                    u,
                    mu_old,
                    ls_old,
                    adv: [1.2, -0.8, 0.4, -1.5][i],
                    v_old: [0.0, 1.0, -0.5, 2.0][i],
                    target: [3.0, 0.9, -2.0, 2.1][i],
                }
            })
            .collect();
        let x = obs_tensor(&obs).unwrap();
        let t2 = |f: &dyn Fn(&Sample) -> Vec<f32>| {
            Tensor::from_vec(
                samples.iter().flat_map(f).collect::<Vec<f32>>(),
                (4, dim),
                &Device::Cpu,
            )
            .unwrap()
        };
        let t1 = |f: &dyn Fn(&Sample) -> f32| {
            Tensor::new(samples.iter().map(f).collect::<Vec<_>>(), &Device::Cpu).unwrap()
        };
        let (u, mo, lo) = (
            t2(&|s| s.u.clone()),
            t2(&|s| s.mu_old.clone()),
            t2(&|s| s.ls_old.clone()),
        );
        let (lp, adv, vo, tg) = (
            t1(&|s| s.logp_old as f32),
            t1(&|s| s.adv as f32),
            t1(&|s| s.v_old as f32),
            t1(&|s| s.target as f32),
        );
        let mb = Minibatch {
            x: &x,
            u: &u,
            logp_old: &lp,
            mu_old: &mo,
            ls_old: &lo,
            adv: &adv,
            v_old: &vo,
            target: &tg,
        };
        let terms = ppo_loss(&actor, &critic, &mb, &cfg, kl_coeff).unwrap();
        let auto = terms.total.backward().unwrap();
        // The hand-derived path.
        let (mu_t, ls_t) = actor.forward(&x).unwrap();
        let v_t = critic.forward(&x).unwrap().squeeze(1).unwrap();
        let batch: Vec<&Sample> = samples.iter().collect();
        let h = head_gradients(
            &mu_t.to_vec2().unwrap(),
            &ls_t.to_vec2().unwrap(),
            &v_t.to_vec1().unwrap(),
            &batch,
            &cfg,
            kl_coeff,
        );
        let clip = terms.clipped.to_scalar::<f32>().unwrap() as f64;
        assert!(
            clip > 0.0 && clip < 1.0,
            "some but not all ratios clipped: {clip}"
        );
        assert!(
            (h.loss - terms.total.to_scalar::<f32>().unwrap() as f64).abs() < 1e-4,
            "{} vs {}",
            h.loss,
            terms.total
        );
        assert!((h.clip_fraction - clip).abs() < 1e-12);
        let g =
            |v: Vec<f32>, shape: (usize, usize)| Tensor::from_vec(v, shape, &Device::Cpu).unwrap();
        let vjp = ((mu_t * g(h.g_mu, (4, dim))).unwrap().sum_all().unwrap()
            + (ls_t * g(h.g_log_std, (4, dim)))
                .unwrap()
                .sum_all()
                .unwrap())
        .unwrap();
        let vjp = (vjp
            + (v_t * Tensor::from_vec(h.g_value, 4, &Device::Cpu).unwrap())
                .unwrap()
                .sum_all()
                .unwrap())
        .unwrap();
        let hand = vjp.backward().unwrap();
        let mut vars = actor.vars();
        vars.extend(critic.vars());
        for (k, var) in vars.iter().enumerate() {
            let a = auto
                .get(var.as_tensor())
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let b = hand
                .get(var.as_tensor())
                .unwrap()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            let scale = a.iter().fold(1e-3f32, |m, x| m.max(x.abs()));
            for (x, y) in a.iter().zip(&b) {
                assert!(
                    (x - y).abs() <= 1e-4 * scale,
                    "{preset} {dim} wide, entropy {entropy_coeff}, var {k}: {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn gaussian_log_prob_matches_the_closed_form_and_the_tensor_version() {
    let u = [0.3, -1.2, 0.0, 2.0];
    let mu = [0.1, -1.0, 0.5, 1.0];
    let ls = [0.0, -0.5, 0.7, -1.0];
    // Closed form, one component at a time: log(exp(−z²/2) / (σ √(2π))).
    let closed: f64 = (0..4)
        .map(|j| {
            let s = f64::exp(ls[j]);
            let z = (u[j] - mu[j]) / s;
            ((-0.5 * z * z).exp() / (s * (2.0 * std::f64::consts::PI).sqrt())).ln()
        })
        .sum();
    assert!((gaussian_log_prob(&u, &mu, &ls) - closed).abs() < 1e-12);
    let t = |v: &[f64; 4]| Tensor::new(&[v.map(|x| x as f32)], &Device::Cpu).unwrap();
    let lt = log_prob_tensor(&t(&u), &t(&mu), &t(&ls))
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()[0] as f64;
    assert!((lt - closed).abs() < 1e-5, "{lt} vs {closed}");
}

#[test]
fn tanh_log_prob_is_the_density_of_the_squashed_action() {
    let (mu, ls) = (0.4, -0.3);
    // Closed form of the density of a = tanh(u): N(atanh a) / (1 − a²).
    for a in [-0.99, -0.5, 0.0, 0.3, 0.95] {
        let u: f64 = f64::atanh(a);
        let s = f64::exp(ls);
        let z = (u - mu) / s;
        let density =
            (-0.5 * z * z).exp() / (s * (2.0 * std::f64::consts::PI).sqrt()) / (1.0 - a * a);
        let lp = tanh_gaussian_log_prob(&[u], &[mu], &[ls]);
        assert!(
            (lp - density.ln()).abs() < 1e-9,
            "a {a}: {lp} vs {}",
            density.ln()
        );
    }
    // The density integrates to 1 over (−1, 1) (midpoint rule in u-space would hide the Jacobian, so integrate
    // in a-space).
    let m = 200_000;
    let total: f64 = (0..m)
        .map(|i| {
            let a = -1.0 + (i as f64 + 0.5) * 2.0 / m as f64;
            tanh_gaussian_log_prob(&[a.atanh()], &[mu], &[ls]).exp() * 2.0 / m as f64
        })
        .sum();
    assert!((total - 1.0).abs() < 1e-4, "{total}");
}

#[test]
fn the_stable_tanh_jacobian_agrees_with_the_naive_one_and_stays_finite() {
    for u in [-3.0, -0.7, 0.0, 0.2, 2.5] {
        let naive = (1.0 - f64::tanh(u).powi(2)).ln();
        assert!((log_one_minus_tanh_sq(u) - naive).abs() < 1e-10, "u {u}");
    }
    // At |u| = 40 the naive form is log(0) = −inf; the stable one is ≈ 2 log 2 − 2|u|.
    assert!(((1.0 - f64::tanh(40.0).powi(2)).ln()).is_infinite());
    let stable = log_one_minus_tanh_sq(40.0);
    assert!(
        (stable - (2.0 * std::f64::consts::LN_2 - 80.0)).abs() < 1e-9,
        "{stable}"
    );
    assert!((log_one_minus_tanh_sq(-40.0) - stable).abs() < 1e-9);
}

#[test]
fn the_tensor_kl_is_zero_for_equal_gaussians_and_matches_the_closed_form() {
    let t = |v: [f32; 4]| Tensor::new(&[v], &Device::Cpu).unwrap();
    let (m0, l0) = ([0.1f32, 0.2, -0.3, 0.0], [0.0f32, -0.5, 0.3, -1.0]);
    let (m1, l1) = ([0.0f32, 0.5, -0.3, 0.4], [0.2f32, -0.2, 0.3, -0.7]);
    let same = kl_tensor(&t(m0), &t(l0), &t(m0), &t(l0))
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()[0];
    assert!(same.abs() < 1e-7);
    let kl = kl_tensor(&t(m0), &t(l0), &t(m1), &t(l1))
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()[0] as f64;
    let closed: f64 = (0..4)
        .map(|j| {
            let (s0, s1) = ((l0[j] as f64).exp(), (l1[j] as f64).exp());
            (s1 / s0).ln()
                + (s0 * s0 + (m0[j] - m1[j]) as f64 * (m0[j] - m1[j]) as f64) / (2.0 * s1 * s1)
                - 0.5
        })
        .sum();
    assert!((kl - closed).abs() < 1e-5, "{kl} vs {closed}");
}

#[test]
fn presets_and_validation() {
    let p = PpoConfig::preset(Preset::Paper);
    assert_eq!(
        (p.rollouts_per_iteration, p.epochs, p.minibatch_size),
        (32, 50, 2)
    );
    assert_eq!(
        (
            p.learning_rate,
            p.clip,
            p.kl_coeff,
            p.kl_target,
            p.value_clip
        ),
        (5e-5, 0.3, 0.2, 0.01, Some(10.0))
    );
    assert_eq!(
        (p.log_std, p.squash),
        (LogStd::StateDependent, Squash::Clip)
    );
    let t = PpoConfig::preset(Preset::Tuned);
    assert_eq!(
        (t.log_std, t.squash, t.value_clip, t.scale_rewards),
        (LogStd::Free, Squash::Tanh, None, true)
    );
    assert!((t.initial_log_std.exp() - 0.5).abs() < 1e-12);
    p.validate().unwrap();
    t.validate().unwrap();
    let e = PpoConfig {
        minibatch_size: 64,
        ..p.clone()
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("minibatch_size"), "{e}");
    let e = PpoConfig {
        learning_rate: f64::NAN,
        ..p.clone()
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("learning_rate"), "{e}");
    let e = PpoConfig {
        value_clip: Some(-1.0),
        ..p
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("value_clip"), "{e}");
}

#[test]
fn initial_policies_have_the_configured_std_and_near_zero_means() {
    for (kind, l0) in [(LogStd::StateDependent, 0.0), (LogStd::Free, 0.5f64.ln())] {
        let actor = Actor::new(&mut seeded(3, INIT_SALT, 0), 6, kind, l0, Squash::Tanh).unwrap();
        let d = actor
            .distribution(&[[0.5; OBS_DIM], [-0.3; OBS_DIM]])
            .unwrap();
        for (mu, ls) in d {
            assert_eq!((mu.len(), ls.len()), (6, 6));
            assert!(mu.iter().all(|m| m.abs() < 0.05), "{mu:?}");
            assert!(ls.iter().all(|l| (*l as f64 - l0).abs() < 0.05), "{ls:?}");
        }
    }
}

#[test]
fn running_stats_give_the_population_std() {
    let mut s = RunningStats::default();
    for x in [1.0, 2.0, 3.0, 4.0] {
        s.push(x);
    }
    assert!((s.mean - 2.5).abs() < 1e-12);
    assert!((s.std() - 1.25f64.sqrt()).abs() < 1e-12);
}

/// A one-step task of any action width: the reward is −Σ (a_j − 0.5 sin j)², the context 12 seeded numbers.
struct Target {
    dim: usize,
}

impl Episodes for Target {
    type Context = ();
    fn reset(&self, index: u64) -> Result<((), [f32; OBS_DIM]), String> {
        Ok((
            (),
            std::array::from_fn(|j| ((index * 13 + j as u64) as f32 * 0.71).sin()),
        ))
    }
    fn step(&self, _: &(), action: &[f32]) -> Result<StepOutcome, String> {
        if action.len() != self.dim {
            return Err(format!(
                "{} components, expected {}",
                action.len(),
                self.dim
            ));
        }
        let d2: f32 = action
            .iter()
            .enumerate()
            .map(|(j, a)| (a - 0.5 * (j as f32).sin()).powi(2))
            .sum();
        Ok(StepOutcome {
            reward: -d2,
            f1: None,
        })
    }
}

fn tiny(preset: Preset) -> PpoConfig {
    PpoConfig {
        rollouts_per_iteration: 4,
        epochs: 2,
        ..PpoConfig::preset(preset)
    }
}

#[test]
fn a_run_of_six_or_eight_components_steps_and_acts_with_that_many() {
    for (preset, dim) in [(Preset::Paper, 6), (Preset::Tuned, 8)] {
        let mut run = Ppo::new(tiny(preset), 3, dim).unwrap();
        assert_eq!(run.action_dim(), dim);
        // The environment refuses any other width, so two iterations prove the sampled actions' width.
        for _ in 0..2 {
            run.iterate(&Target { dim }).unwrap();
        }
        let obs = [0.2f32; OBS_DIM];
        assert_eq!(run.actor().mean_action(&obs).unwrap().len(), dim);
        let a = run
            .actor()
            .sample_action(&obs, &mut seeded(1, SAMPLE_SALT, 0))
            .unwrap();
        assert_eq!(a.len(), dim);
        assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)), "{a:?}");
    }
}

#[test]
fn an_entropy_bonus_keeps_the_policy_wider_than_without_it() {
    // On a task whose optimum is a point, the surrogate narrows the Gaussian; the bonus pushes every log σ up.
    let std_after = |entropy_coeff: f64| {
        let cfg = PpoConfig {
            rollouts_per_iteration: 8,
            epochs: 10,
            learning_rate: 3e-3,
            entropy_coeff,
            ..PpoConfig::preset(Preset::Tuned)
        };
        let mut run = Ppo::new(cfg, 3, 4).unwrap();
        for _ in 0..6 {
            run.iterate(&Target { dim: 4 }).unwrap();
        }
        run.log().last().unwrap().policy_std
    };
    let (without, with) = (std_after(0.0), std_after(1.0));
    assert!(
        with > without * 1.05,
        "std {with} with the bonus, {without} without"
    );
}

#[test]
fn a_zero_entropy_coefficient_is_left_out_of_the_configuration_file() {
    let text = serde_json::to_string(&PpoConfig::preset(Preset::Tuned)).unwrap();
    assert!(!text.contains("entropy_coeff"), "{text}");
    let with = PpoConfig {
        entropy_coeff: 0.01,
        ..PpoConfig::preset(Preset::Tuned)
    };
    let text = serde_json::to_string(&with).unwrap();
    assert_eq!(serde_json::from_str::<PpoConfig>(&text).unwrap(), with);
    let e = PpoConfig {
        entropy_coeff: -0.1,
        ..with
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert_eq!(
        e,
        "invalid ppo config: entropy_coeff must be finite and non-negative, got -0.1"
    );
}

#[test]
fn an_actor_without_components_is_refused() {
    let e = Ppo::new(tiny(Preset::Tuned), 3, 0).unwrap_err().to_string();
    assert_eq!(
        e,
        "invalid ppo config: the actor needs at least one action component"
    );
}

#[test]
fn a_wide_run_resumes_bit_identically_and_only_its_checkpoint_names_the_width() {
    for dim in [4, 6] {
        let env = Target { dim };
        let mut whole = Ppo::new(tiny(Preset::Tuned), 9, dim).unwrap();
        for _ in 0..2 {
            whole.iterate(&env).unwrap();
        }
        let mut first = Ppo::new(tiny(Preset::Tuned), 9, dim).unwrap();
        first.iterate(&env).unwrap();
        let text = serde_json::to_string(&first.checkpoint().unwrap()).unwrap();
        // A pull's width is left out of the file (older checkpoints read as 4); another width is written.
        assert_eq!(text.contains("\"action_dim\":6"), dim == 6, "{dim}");
        assert_eq!(text.contains("action_dim"), dim != 4, "{dim}");
        let mut resumed = Ppo::from_checkpoint(serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(resumed.action_dim(), dim);
        resumed.iterate(&env).unwrap();
        assert_eq!(
            whole.actor().named().unwrap(),
            resumed.actor().named().unwrap(),
            "{dim} wide: the resumed actor differs"
        );
    }
}

#[test]
fn an_actor_read_with_another_width_is_a_format_error() {
    for kind in [LogStd::StateDependent, LogStd::Free] {
        let actor = Actor::new(&mut seeded(3, INIT_SALT, 0), 6, kind, 0.0, Squash::Clip).unwrap();
        let map: std::collections::HashMap<String, (Vec<usize>, Vec<f32>)> = actor
            .named()
            .unwrap()
            .into_iter()
            .map(|(n, s, v)| (n, (s, v)))
            .collect();
        let back = Actor::from_named(kind, Squash::Clip, 6, &map).unwrap();
        assert_eq!(back.named().unwrap(), actor.named().unwrap());
        let e = Actor::from_named(kind, Squash::Clip, 8, &map).unwrap_err();
        assert!(matches!(e, PpoError::Format(_)), "{e}");
        let expected = match kind {
            LogStd::StateDependent => "tensor actor.4.weight has shape [12, 50], expected [16, 50]",
            LogStd::Free => "tensor actor.log_std is not 8 finite numbers",
        };
        assert_eq!(e.to_string(), expected);
    }
}
