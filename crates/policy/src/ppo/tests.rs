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
    for (preset, kl_coeff) in [(Preset::Paper, 0.7), (Preset::Tuned, 0.2)] {
        let cfg = PpoConfig {
            value_clip: Some(0.5),
            ..PpoConfig::preset(preset)
        };
        let mut rng = seeded(5, INIT_SALT, 0);
        let actor = Actor::new(&mut rng, cfg.log_std, cfg.initial_log_std, cfg.squash).unwrap();
        let critic = Tower::new(&mut rng, 1, 1.0, &[0.3]).unwrap();
        let obs: Vec<[f32; OBS_DIM]> = (0..4)
            .map(|i| std::array::from_fn(|j| ((i * 7 + j) as f32 * 0.37).sin()))
            .collect();
        let d = actor.distribution(&obs).unwrap();
        // Old policies shifted so ratios land inside and outside the clip range, the KL is non-zero, and the value
        // clip is active for some samples.
        let samples: Vec<Sample> = (0..4)
            .map(|i| {
                let mu_old: [f32; 4] =
                    std::array::from_fn(|j| d[i].0[j] + 0.3 * ((i + j) as f32).cos());
                let ls_old: [f32; 4] = std::array::from_fn(|j| d[i].1[j] - 0.2 + 0.1 * j as f32);
                let u: [f32; 4] =
                    std::array::from_fn(|j| mu_old[j] + 0.5 * ((3 * i + j) as f32).sin());
                Sample {
                    u,
                    logp_old: gaussian_log_prob(
                        &u.map(f64::from),
                        &mu_old.map(f64::from),
                        &ls_old.map(f64::from),
                    ),
                    mu_old,
                    ls_old,
                    adv: [1.2, -0.8, 0.4, -1.5][i],
                    v_old: [0.0, 1.0, -0.5, 2.0][i],
                    target: [3.0, 0.9, -2.0, 2.1][i],
                }
            })
            .collect();
        let x = obs_tensor(&obs).unwrap();
        let t2 = |f: &dyn Fn(&Sample) -> [f32; 4]| {
            Tensor::from_vec(
                samples.iter().flat_map(f).collect::<Vec<f32>>(),
                (4, 4),
                &Device::Cpu,
            )
            .unwrap()
        };
        let t1 = |f: &dyn Fn(&Sample) -> f32| {
            Tensor::new(samples.iter().map(f).collect::<Vec<_>>(), &Device::Cpu).unwrap()
        };
        let (u, mo, lo) = (t2(&|s| s.u), t2(&|s| s.mu_old), t2(&|s| s.ls_old));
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
        let vjp = ((mu_t * g(h.g_mu, (4, 4))).unwrap().sum_all().unwrap()
            + (ls_t * g(h.g_log_std, (4, 4))).unwrap().sum_all().unwrap())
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
                    "{preset} var {k}: {x} vs {y}"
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
        let actor = Actor::new(&mut seeded(3, INIT_SALT, 0), kind, l0, Squash::Tanh).unwrap();
        let d = actor
            .distribution(&[[0.5; OBS_DIM], [-0.3; OBS_DIM]])
            .unwrap();
        for (mu, ls) in d {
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
