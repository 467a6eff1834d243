//! Adam (Kingma & Ba 2015) in the TF1 form RLlib's PPO ran, with optional global-norm gradient clipping.

use candle_core::{Device, Tensor, Var};
use serde::{Deserialize, Serialize};

use super::config::{PpoConfig, PpoError};
use super::network::values;

/// Adam moments of one variable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Moments {
    pub(super) m: Vec<f32>,
    pub(super) v: Vec<f32>,
}

/// One Adam step over all variables `vars` (with their `moments`), after the optional global-norm clip;
/// `adam_steps` counts the steps taken (Adam's `t`).
pub(super) fn adam_step(
    config: &PpoConfig,
    vars: &[Var],
    moments: &mut [Moments],
    adam_steps: &mut u64,
    grads: &candle_core::backprop::GradStore,
) -> Result<(), PpoError> {
    let mut g: Vec<Vec<f32>> = vars
        .iter()
        .map(|v| match grads.get(v.as_tensor()) {
            Some(t) => t.flatten_all()?.to_vec1::<f32>(),
            None => Ok(vec![0.0; v.elem_count()]),
        })
        .collect::<candle_core::Result<_>>()?;
    if let Some(max) = config.max_grad_norm {
        // Global-norm clipping (Pascanu et al. 2013): g ← g · min(1, max / ‖g‖).
        let norm = g
            .iter()
            .flatten()
            .map(|&x| (x as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        if norm > max {
            let s = (max / norm) as f32;
            g.iter_mut().flatten().for_each(|x| *x *= s);
        }
    }
    *adam_steps += 1;
    let t = *adam_steps as i32;
    let (b1, b2) = (config.beta1, config.beta2);
    // Kingma & Ba 2015 §2, the "efficient" form TF1's AdamOptimizer uses:
    // lr_t = lr·sqrt(1 − β2^t)/(1 − β1^t); θ ← θ − lr_t · m / (sqrt(v) + ε̂).
    let lr_t = (config.learning_rate * (1.0 - b2.powi(t)).sqrt() / (1.0 - b1.powi(t))) as f32;
    let (b1, b2, eps) = (b1 as f32, b2 as f32, config.epsilon as f32);
    for ((var, grad), mom) in vars.iter().zip(&g).zip(moments.iter_mut()) {
        let mut p = values(var)?;
        for i in 0..p.len() {
            mom.m[i] = b1 * mom.m[i] + (1.0 - b1) * grad[i];
            mom.v[i] = b2 * mom.v[i] + (1.0 - b2) * grad[i] * grad[i];
            p[i] -= lr_t * mom.m[i] / (mom.v[i].sqrt() + eps);
        }
        var.set(&Tensor::from_vec(p, var.shape(), &Device::Cpu)?)?;
    }
    Ok(())
}
