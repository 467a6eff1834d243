//! The one dense layer both networks use (the supervised [`crate::mlp`] and the PPO actor and critic):
//! `y = x Wᵀ + b` with `W` of shape `[out, in]` and `b` of shape `[out]`, PyTorch's `nn.Linear` convention.

use candle_core::{Tensor, Var};

/// One dense layer, `y = x Wᵀ + b` with `W` `[out, in]` (PyTorch convention).
#[derive(Clone, Debug)]
pub(crate) struct Dense {
    /// Weight `[out, in]`.
    pub(crate) weight: Var,
    /// Bias `[out]`.
    pub(crate) bias: Var,
}

impl Dense {
    /// The layer on a batch `[n, in]`, giving `[n, out]`: `x Wᵀ + b` (PyTorch `nn.Linear`).
    pub(crate) fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        x.matmul(&self.weight.as_tensor().t()?)?
            .broadcast_add(self.bias.as_tensor())
    }
}
