//! The supervised policy network of the paper on candle: 12 → 32 → 32 → 4, ReLU, ReLU, tanh (docs/REFERENCE.md §10,
//! docs/NETWORKS.md §4).
//!
//! Layout: every dense layer computes `y = x Wᵀ + b` with `W` of shape `[out, in]` and `b` of shape `[out]`, the
//! PyTorch `nn.Linear` convention. The tensor names are those of PyTorch's
//! `nn.Sequential(Linear(12, 32), ReLU(), Linear(32, 32), ReLU(), Linear(32, 4), Tanh())` state dict
//! ([`TENSOR_NAMES`]), so a saved model loads into that module with `load_state_dict` unchanged.
//!
//! The input may be standardised ([`InputNormalisation`]); the paper feeds the raw observation (docs/REFERENCE.md §8:
//! "no normalisation anywhere"), which is [`InputNormalisation::None`].
//!
//! The input width is held by the network ([`Mlp::inputs`]): the paper's 12-number observation ([`INPUT_DIM`]), or
//! that observation followed by conditioning numbers (a target-conditioned policy appends a one-hot of the target,
//! docs/NETWORKS.md). The transform acts on the 12 observation numbers only; the conditioning numbers pass through
//! unchanged, so a one-hot stays a one-hot whatever the statistics. A 12-wide network computes exactly what it did
//! before the width was generalised (the same tensors, the same bits).
//!
//! Initialisation is Keras's default, done with our own seeded generator so it is reproducible: Glorot-uniform
//! kernels `W ~ U(−l, l)`, `l = sqrt(6 / (fan_in + fan_out))` (Glorot & Bengio 2010, eq. 16), and zero biases.

use candle_core::{DType, Device, Tensor, Var};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::dense::Dense;

/// Width of the input (the 12-number pose observation).
pub const INPUT_DIM: usize = crate::OBSERVATION_DIM;
/// Width of the output of the paper's network (the normalised pull gx, gy, rx, ry).
pub const OUTPUT_DIM: usize = crate::ACTION_DIM;
/// Layer widths from input to output of the paper's network (docs/REFERENCE.md §10).
pub const LAYER_SIZES: [usize; 4] = layer_sizes(OUTPUT_DIM);

/// Layer widths from input to output of a network with `outputs` outputs: the paper's hidden layers
/// (docs/REFERENCE.md §10) with an output layer as wide as the action (6 or 8 numbers for the opt-in action
/// spaces).
pub const fn layer_sizes(outputs: usize) -> [usize; 4] {
    layer_sizes_with(INPUT_DIM, outputs)
}

/// Layer widths from input to output of a network reading `inputs` numbers (the observation's [`INPUT_DIM`] plus
/// any conditioning numbers) and writing `outputs`: the paper's hidden layers between.
pub const fn layer_sizes_with(inputs: usize, outputs: usize) -> [usize; 4] {
    [inputs, 32, 32, outputs]
}
/// Activation after each dense layer (docs/REFERENCE.md §10).
pub const ACTIVATIONS: [Activation; 3] = [Activation::Relu, Activation::Relu, Activation::Tanh];
/// Weight and bias tensor names of each dense layer, PyTorch `nn.Sequential` state-dict names (the activations
/// occupy the odd indices).
pub const TENSOR_NAMES: [(&str, &str); 3] = [
    ("0.weight", "0.bias"),
    ("2.weight", "2.bias"),
    ("4.weight", "4.bias"),
];

/// Smallest input standard deviation used for standardisation; a constant input gets 1 instead.
pub const MIN_INPUT_STD: f32 = 1e-6;

/// An element-wise activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Activation {
    /// max(0, x).
    Relu,
    /// tanh(x), keeping the action inside [-1, 1].
    Tanh,
}

/// How the observation is transformed before the first layer (the 12 observation numbers only; conditioning inputs
/// after them pass through unchanged).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum InputNormalisation {
    /// The raw observation (the paper).
    None,
    /// `(x − mean) / std` per component, with the statistics of the training inputs.
    Standardise {
        /// Mean of each observation component over the training inputs (metres or radians).
        mean: [f32; INPUT_DIM],
        /// Population standard deviation of each component (metres or radians), at least [`MIN_INPUT_STD`].
        std: [f32; INPUT_DIM],
    },
}

impl InputNormalisation {
    /// The statistics of `inputs` (population mean and standard deviation, accumulated in f64 in order); a
    /// component whose deviation is below [`MIN_INPUT_STD`] gets 1 so it passes through centred.
    pub fn fit(inputs: &[[f32; INPUT_DIM]]) -> InputNormalisation {
        let n = inputs.len().max(1) as f64;
        let mut mean = [0.0f32; INPUT_DIM];
        let mut std = [1.0f32; INPUT_DIM];
        for i in 0..INPUT_DIM {
            let m = inputs.iter().map(|x| x[i] as f64).sum::<f64>() / n;
            let var = inputs
                .iter()
                .map(|x| (x[i] as f64 - m).powi(2))
                .sum::<f64>()
                / n;
            mean[i] = m as f32;
            let s = var.sqrt() as f32;
            std[i] = if s >= MIN_INPUT_STD { s } else { 1.0 };
        }
        InputNormalisation::Standardise { mean, std }
    }

    /// Applies the transform to one observation.
    pub fn apply(&self, x: &[f32; INPUT_DIM]) -> [f32; INPUT_DIM] {
        match self {
            InputNormalisation::None => *x,
            InputNormalisation::Standardise { mean, std } => {
                std::array::from_fn(|i| (x[i] - mean[i]) / std[i])
            }
        }
    }

    /// Checks the statistics are finite and the deviations positive.
    pub fn validate(&self) -> Result<(), MlpError> {
        if let InputNormalisation::Standardise { mean, std } = self {
            if let Some(i) = mean.iter().position(|v| !v.is_finite()) {
                return Err(MlpError::Invalid(format!(
                    "normalisation mean[{i}] is {}, not finite",
                    mean[i]
                )));
            }
            if let Some(i) = std
                .iter()
                .position(|v| !v.is_finite() || *v < MIN_INPUT_STD)
            {
                return Err(MlpError::Invalid(format!(
                    "normalisation std[{i}] is {}, not a finite number >= {MIN_INPUT_STD}",
                    std[i]
                )));
            }
        }
        Ok(())
    }
}

/// Why a network could not be built or run.
#[derive(Debug, thiserror::Error)]
pub enum MlpError {
    /// Parameters of the wrong shape or value.
    #[error("{0}")]
    Invalid(String),
    /// candle reported an error.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// Plain copies of one dense layer's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerParameters {
    /// Weight matrix `[out, in]`, row-major.
    pub weight: Vec<f32>,
    /// Bias `[out]`.
    pub bias: Vec<f32>,
}

/// One dense layer and the activation after it.
#[derive(Clone, Debug)]
struct Layer {
    dense: Dense,
    activation: Activation,
}

/// The policy network: three dense layers on the CPU in f32, plus the input transform.
#[derive(Clone, Debug)]
pub struct Mlp {
    layers: Vec<Layer>,
    input: InputNormalisation,
    /// Width of the input layer: [`INPUT_DIM`] observation numbers, then `inputs - INPUT_DIM` conditioning numbers.
    inputs: usize,
    /// Width of the output layer.
    outputs: usize,
}

impl Mlp {
    /// A freshly initialised network with `outputs` outputs ([`OUTPUT_DIM`] for the paper's): Glorot-uniform
    /// weights drawn in layer order, row-major, from `rng`; zero biases (Keras defaults, docs/NETWORKS.md §4).
    pub fn glorot(
        rng: &mut impl Rng,
        input: InputNormalisation,
        outputs: usize,
    ) -> Result<Mlp, MlpError> {
        Mlp::glorot_with_inputs(rng, input, INPUT_DIM, outputs)
    }

    /// A freshly initialised network reading `inputs` numbers (at least [`INPUT_DIM`]: the observation, then the
    /// conditioning numbers), drawn as [`Mlp::glorot`] draws (the same draws for `inputs` = [`INPUT_DIM`]).
    pub fn glorot_with_inputs(
        rng: &mut impl Rng,
        input: InputNormalisation,
        inputs: usize,
        outputs: usize,
    ) -> Result<Mlp, MlpError> {
        check_inputs(inputs)?;
        let sizes = layer_sizes_with(inputs, outputs);
        let layers = (0..ACTIVATIONS.len())
            .map(|k| {
                let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
                // Glorot & Bengio (2010) eq. 16: U(-l, l), l = sqrt(6 / (fan_in + fan_out)).
                let limit = (6.0 / (fan_in + fan_out) as f64).sqrt() as f32;
                let weight = (0..fan_in * fan_out)
                    .map(|_| rng.random_range(-limit..limit))
                    .collect();
                LayerParameters {
                    weight,
                    bias: vec![0.0; fan_out],
                }
            })
            .collect::<Vec<_>>();
        Mlp::from_parameters_with_inputs(&layers, input, inputs, outputs)
    }

    /// A network with `outputs` outputs and the given parameters; refuses wrong lengths and non-finite values.
    pub fn from_parameters(
        layers: &[LayerParameters],
        input: InputNormalisation,
        outputs: usize,
    ) -> Result<Mlp, MlpError> {
        Mlp::from_parameters_with_inputs(layers, input, INPUT_DIM, outputs)
    }

    /// A network reading `inputs` numbers (at least [`INPUT_DIM`]) with `outputs` outputs and the given
    /// parameters; refuses wrong lengths and non-finite values.
    pub fn from_parameters_with_inputs(
        layers: &[LayerParameters],
        input: InputNormalisation,
        inputs: usize,
        outputs: usize,
    ) -> Result<Mlp, MlpError> {
        check_inputs(inputs)?;
        input.validate()?;
        if outputs == 0 {
            return Err(MlpError::Invalid(
                "a network needs at least one output".into(),
            ));
        }
        let sizes = layer_sizes_with(inputs, outputs);
        if layers.len() != ACTIVATIONS.len() {
            return Err(MlpError::Invalid(format!(
                "expected {} layers, got {}",
                ACTIVATIONS.len(),
                layers.len()
            )));
        }
        let dense = layers
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
                let (wname, bname) = TENSOR_NAMES[k];
                check_values(wname, &p.weight, fan_in * fan_out)?;
                check_values(bname, &p.bias, fan_out)?;
                let weight = Var::from_tensor(&Tensor::from_slice(
                    &p.weight,
                    (fan_out, fan_in),
                    &Device::Cpu,
                )?)?;
                let bias = Var::from_tensor(&Tensor::from_slice(&p.bias, fan_out, &Device::Cpu)?)?;
                Ok(Layer {
                    dense: Dense { weight, bias },
                    activation: ACTIVATIONS[k],
                })
            })
            .collect::<Result<Vec<_>, MlpError>>()?;
        Ok(Mlp {
            layers: dense,
            input,
            inputs,
            outputs,
        })
    }

    /// Copies of the parameters, layer by layer.
    pub fn parameters(&self) -> Result<Vec<LayerParameters>, MlpError> {
        self.layers
            .iter()
            .map(|d| {
                Ok(LayerParameters {
                    weight: d.dense.weight.as_tensor().flatten_all()?.to_vec1::<f32>()?,
                    bias: d.dense.bias.to_vec1::<f32>()?,
                })
            })
            .collect()
    }

    /// The trainable variables (weight, bias of each layer, in order), for an optimiser.
    pub fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|d| [d.dense.weight.clone(), d.dense.bias.clone()])
            .collect()
    }

    /// The input transform.
    pub fn input(&self) -> &InputNormalisation {
        &self.input
    }

    /// Width of the input layer: [`INPUT_DIM`] for the paper's network, more with conditioning inputs.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of conditioning inputs after the observation (0 for the paper's network).
    pub fn extra_inputs(&self) -> usize {
        self.inputs - INPUT_DIM
    }

    /// Width of the output layer (the action's dimension).
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// The network on a batch `[n, inputs]` of already transformed inputs, giving `[n, outputs]`.
    pub fn forward_transformed(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        for d in &self.layers {
            // Dense layer: h Wᵀ + b (PyTorch nn.Linear).
            h = d.dense.forward(&h)?;
            h = match d.activation {
                Activation::Relu => h.relu()?,
                Activation::Tanh => h.tanh()?,
            };
        }
        Ok(h)
    }

    /// A batch of raw observations as the transformed `[n, 12]` input tensor (a 12-wide network; see
    /// [`Mlp::input_tensor_with`] for conditioning inputs).
    pub fn input_tensor(&self, observations: &[[f32; INPUT_DIM]]) -> candle_core::Result<Tensor> {
        let flat: Vec<f32> = observations
            .iter()
            .flat_map(|o| self.input.apply(o))
            .collect();
        Tensor::from_vec(flat, (observations.len(), INPUT_DIM), &Device::Cpu)
    }

    /// A batch of raw observations, each followed by its conditioning numbers (`extra[i]`, [`Mlp::extra_inputs`]
    /// of them; `extra` may be empty for a 12-wide network), as the transformed `[n, inputs]` input tensor: the
    /// observation transformed, the conditioning numbers as given.
    pub fn input_tensor_with(
        &self,
        observations: &[[f32; INPUT_DIM]],
        extra: &[Vec<f32>],
    ) -> Result<Tensor, MlpError> {
        if self.inputs == INPUT_DIM && extra.iter().all(Vec::is_empty) {
            return Ok(self.input_tensor(observations)?);
        }
        if extra.len() != observations.len() {
            return Err(MlpError::Invalid(format!(
                "{} observations but {} rows of conditioning inputs",
                observations.len(),
                extra.len()
            )));
        }
        let mut flat = Vec::with_capacity(observations.len() * self.inputs);
        for (o, e) in observations.iter().zip(extra) {
            if e.len() != self.extra_inputs() {
                return Err(MlpError::Invalid(format!(
                    "{} conditioning inputs, the network reads {}",
                    e.len(),
                    self.extra_inputs()
                )));
            }
            flat.extend(self.input.apply(o));
            flat.extend_from_slice(e);
        }
        Ok(Tensor::from_vec(
            flat,
            (observations.len(), self.inputs),
            &Device::Cpu,
        )?)
    }

    /// The normalised actions for raw observations, one forward pass over the batch (a 12-wide network).
    pub fn predict_batch(
        &self,
        observations: &[[f32; INPUT_DIM]],
    ) -> Result<Vec<Vec<f32>>, MlpError> {
        self.predict_batch_with(observations, &[])
    }

    /// The normalised actions for raw observations with their conditioning numbers ([`Mlp::input_tensor_with`]),
    /// one forward pass over the batch.
    pub fn predict_batch_with(
        &self,
        observations: &[[f32; INPUT_DIM]],
        extra: &[Vec<f32>],
    ) -> Result<Vec<Vec<f32>>, MlpError> {
        if self.inputs != INPUT_DIM && extra.is_empty() {
            return Err(MlpError::Invalid(format!(
                "the network reads {} conditioning inputs after the observation, none given",
                self.extra_inputs()
            )));
        }
        if observations.is_empty() {
            return Ok(Vec::new());
        }
        let y = self.forward_transformed(&self.input_tensor_with(observations, extra)?)?;
        Ok(y.to_dtype(DType::F32)?.to_vec2::<f32>()?)
    }

    /// The normalised action ([`Mlp::outputs`] numbers) for one raw observation (a batch of one, so the same bits
    /// whichever caller; a 12-wide network).
    pub fn predict(&self, observation: &[f32; INPUT_DIM]) -> Result<Vec<f32>, MlpError> {
        let mut rows = self.predict_batch(std::slice::from_ref(observation))?;
        Ok(rows.swap_remove(0))
    }

    /// The normalised action for one raw observation followed by its conditioning numbers (a batch of one).
    pub fn predict_with(
        &self,
        observation: &[f32; INPUT_DIM],
        extra: &[f32],
    ) -> Result<Vec<f32>, MlpError> {
        let mut rows =
            self.predict_batch_with(std::slice::from_ref(observation), &[extra.to_vec()])?;
        Ok(rows.swap_remove(0))
    }
}

/// The input width must hold the observation.
fn check_inputs(inputs: usize) -> Result<(), MlpError> {
    if inputs < INPUT_DIM {
        return Err(MlpError::Invalid(format!(
            "a network reads at least the {INPUT_DIM} observation numbers, not {inputs}"
        )));
    }
    Ok(())
}

fn check_values(name: &str, values: &[f32], len: usize) -> Result<(), MlpError> {
    if values.len() != len {
        return Err(MlpError::Invalid(format!(
            "{name} has {} values, expected {len}",
            values.len()
        )));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(MlpError::Invalid(format!(
            "{name} holds a non-finite value ({}) at index {i}",
            values[i]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn glorot_init_is_seeded_bounded_and_has_zero_biases() {
        let a = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(3),
            InputNormalisation::None,
            OUTPUT_DIM,
        )
        .unwrap();
        let b = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(3),
            InputNormalisation::None,
            OUTPUT_DIM,
        )
        .unwrap();
        let c = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(4),
            InputNormalisation::None,
            OUTPUT_DIM,
        )
        .unwrap();
        let (pa, pb, pc) = (
            a.parameters().unwrap(),
            b.parameters().unwrap(),
            c.parameters().unwrap(),
        );
        assert_eq!(pa, pb);
        assert_ne!(pa, pc);
        for (k, layer) in pa.iter().enumerate() {
            let limit = (6.0 / (LAYER_SIZES[k] + LAYER_SIZES[k + 1]) as f32).sqrt();
            assert_eq!(layer.weight.len(), LAYER_SIZES[k] * LAYER_SIZES[k + 1]);
            assert!(layer.weight.iter().all(|w| w.abs() <= limit));
            // A uniform draw uses the range: the largest magnitude is near the limit.
            let max = layer.weight.iter().fold(0.0f32, |m, w| m.max(w.abs()));
            assert!(
                max > 0.8 * limit,
                "layer {k}: max |w| {max} vs limit {limit}"
            );
            assert!(layer.bias.iter().all(|&b| b == 0.0));
        }
    }

    #[test]
    fn forward_matches_a_hand_computed_network() {
        // W1 = I-like selector, everything else chosen so the result is easy to compute by hand.
        let mut layers: Vec<LayerParameters> = (0..3)
            .map(|k| LayerParameters {
                weight: vec![0.0; LAYER_SIZES[k] * LAYER_SIZES[k + 1]],
                bias: vec![0.0; LAYER_SIZES[k + 1]],
            })
            .collect();
        layers[0].weight[0] = 1.0; // h1[0] = relu(x0)
        layers[0].weight[12 + 1] = -1.0; // h1[1] = relu(-x1)
        layers[1].weight[0] = 2.0; // h2[0] = relu(2 h1[0] + 0.5)
        layers[1].bias[0] = 0.5;
        layers[1].weight[32 + 1] = 1.0; // h2[1] = relu(h1[1])
        layers[2].weight[0] = 1.0; // y0 = tanh(h2[0])
        layers[2].weight[32 + 1] = -0.5; // y1 = tanh(-0.5 h2[1] + 0.1)
        layers[2].bias[1] = 0.1;
        let mlp = Mlp::from_parameters(&layers, InputNormalisation::None, OUTPUT_DIM).unwrap();
        let mut x = [0.0f32; 12];
        x[0] = 0.3;
        x[1] = -0.8;
        let y = mlp.predict(&x).unwrap();
        assert!((y[0] - (2.0f32 * 0.3 + 0.5).tanh()).abs() < 1e-6, "{y:?}");
        assert!((y[1] - (-0.5f32 * 0.8 + 0.1).tanh()).abs() < 1e-6, "{y:?}");
        assert_eq!(y[2], 0.0);
        x[0] = -1.0; // relu cuts it: y0 = tanh(0.5)
        assert!((mlp.predict(&x).unwrap()[0] - 0.5f32.tanh()).abs() < 1e-6);
    }

    #[test]
    fn outputs_stay_inside_the_action_box() {
        let mlp = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(1),
            InputNormalisation::None,
            OUTPUT_DIM,
        )
        .unwrap();
        let y = mlp.predict(&[1e4; 12]).unwrap();
        assert!(y.iter().all(|v| (-1.0..=1.0).contains(v)), "{y:?}");
    }

    #[test]
    fn standardisation_centres_and_scales_and_tolerates_a_constant_input() {
        let inputs: Vec<[f32; 12]> = (0..4)
            .map(|i| std::array::from_fn(|j| if j == 5 { 2.0 } else { i as f32 }))
            .collect();
        let norm = InputNormalisation::fit(&inputs);
        let InputNormalisation::Standardise { mean, std } = &norm else {
            panic!()
        };
        assert_eq!(mean[0], 1.5);
        assert!((std[0] - 1.25f32.sqrt()).abs() < 1e-6);
        assert_eq!(std[5], 1.0, "a constant component passes through");
        assert_eq!(norm.apply(&inputs[3])[5], 0.0);
        assert!((norm.apply(&inputs[3])[0] - 1.5 / 1.25f32.sqrt()).abs() < 1e-6);
        norm.validate().unwrap();
    }

    #[test]
    fn non_finite_or_misshapen_parameters_are_refused() {
        let good = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(1),
            InputNormalisation::None,
            OUTPUT_DIM,
        )
        .unwrap()
        .parameters()
        .unwrap();
        let mut nan = good.clone();
        nan[1].weight[7] = f32::NAN;
        let e = Mlp::from_parameters(&nan, InputNormalisation::None, OUTPUT_DIM)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("2.weight") && e.contains("non-finite") && e.contains("index 7"),
            "{e}"
        );
        let mut short = good.clone();
        short[2].bias.pop();
        let e = Mlp::from_parameters(&short, InputNormalisation::None, OUTPUT_DIM)
            .unwrap_err()
            .to_string();
        assert!(e.contains("4.bias has 3 values, expected 4"), "{e}");
        let bad_norm = InputNormalisation::Standardise {
            mean: [0.0; 12],
            std: [0.0; 12],
        };
        assert!(Mlp::from_parameters(&good, bad_norm, OUTPUT_DIM).is_err());
    }

    #[test]
    fn a_wider_input_reads_the_conditioning_numbers_raw_after_the_transformed_observation() {
        let norm = InputNormalisation::Standardise {
            mean: [1.0; 12],
            std: [2.0; 12],
        };
        let wide =
            Mlp::glorot_with_inputs(&mut ChaCha8Rng::seed_from_u64(5), norm, 12 + 3, 4).unwrap();
        assert_eq!((wide.inputs(), wide.extra_inputs()), (15, 3));
        assert_eq!(wide.parameters().unwrap()[0].weight.len(), 15 * 32);
        let x = wide
            .input_tensor_with(&[[3.0; 12]], &[vec![0.0, 1.0, 0.0]])
            .unwrap()
            .to_vec2::<f32>()
            .unwrap();
        assert_eq!(x[0][..12], [1.0; 12]);
        assert_eq!(x[0][12..], [0.0, 1.0, 0.0]);
        let a = wide.predict_with(&[0.1; 12], &[1.0, 0.0, 0.0]).unwrap();
        let b = wide.predict_with(&[0.1; 12], &[0.0, 0.0, 1.0]).unwrap();
        assert_ne!(a, b, "the conditioning inputs change the action");
        // Without its conditioning numbers, or with too many, the wide network refuses.
        assert!(wide.predict(&[0.1; 12]).is_err());
        assert!(wide.predict_with(&[0.1; 12], &[1.0; 4]).is_err());
        assert!(
            Mlp::glorot_with_inputs(
                &mut ChaCha8Rng::seed_from_u64(5),
                InputNormalisation::None,
                11,
                4
            )
            .is_err()
        );
    }

    #[test]
    fn the_twelve_wide_constructors_draw_and_compute_the_same_bits() {
        let old = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(8),
            InputNormalisation::None,
            4,
        )
        .unwrap();
        let new = Mlp::glorot_with_inputs(
            &mut ChaCha8Rng::seed_from_u64(8),
            InputNormalisation::None,
            12,
            4,
        )
        .unwrap();
        assert_eq!(old.parameters().unwrap(), new.parameters().unwrap());
        let o = [0.3f32; 12];
        let bits = |v: Vec<f32>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(old.predict(&o).unwrap()),
            bits(new.predict_with(&o, &[]).unwrap())
        );
    }

    #[test]
    fn the_output_layer_is_as_wide_as_asked_and_the_hidden_draws_do_not_change() {
        let pull = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(5),
            InputNormalisation::None,
            4,
        )
        .unwrap();
        let six = Mlp::glorot(
            &mut ChaCha8Rng::seed_from_u64(5),
            InputNormalisation::None,
            6,
        )
        .unwrap();
        assert_eq!(six.outputs(), 6);
        assert_eq!(six.predict(&[0.1; 12]).unwrap().len(), 6);
        let (p, s) = (pull.parameters().unwrap(), six.parameters().unwrap());
        // The hidden layers are drawn first, from the same stream: only the output layer differs.
        assert_eq!(p[..2], s[..2]);
        assert_eq!(s[2].weight.len(), 6 * 32);
        // Parameters of one width do not build a network of another.
        assert!(Mlp::from_parameters(&p, InputNormalisation::None, 6).is_err());
    }
}
