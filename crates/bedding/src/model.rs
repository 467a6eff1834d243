//! Model files: the [`Mlp`] weights as one `.safetensors` file with bedding's metadata in the header.
//!
//! Layout (the safetensors format: an 8-byte little-endian header length, a JSON header, then raw tensor data):
//! six f32 tensors named as PyTorch's `nn.Sequential` state dict ([`TENSOR_NAMES`]), and in the header's
//! `__metadata__` map one entry, [`METADATA_KEY`], holding [`ModelMetadata`] as a JSON string. So
//! `safetensors.torch.load_file(path)` gives a state dict for
//! `nn.Sequential(nn.Linear(12, 32), nn.ReLU(), nn.Linear(32, 32), nn.ReLU(), nn.Linear(32, 4), nn.Tanh())`.
//!
//! [`Model::from_bytes`] checks everything and refuses a file with a one-line [`ModelError`]: not safetensors,
//! truncated, missing or foreign metadata, another format version, wrong tensor names, types or shapes,
//! non-finite weights. This module does no I/O: the caller reads and writes the bytes (atomically).

use std::collections::HashMap;

use candle_core::Device;
use candle_core::safetensors::Load;
use human::Target;
use safetensors::tensor::{Dtype, SafeTensorError, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use task::{Action, OBSERVATION_LEN, OBSERVATION_NAMES, Observation};

use policy::mlp::{
    ACTIVATIONS, Activation, InputNormalisation, LAYER_SIZES, LayerParameters, Mlp, TENSOR_NAMES,
};
use policy::supervised::TrainConfig;

/// The `format` field of the metadata.
pub const MODEL_FORMAT: &str = "bedding-mlp";
/// Version of the model file layout; bump it when a field or tensor changes meaning.
pub const MODEL_FORMAT_VERSION: u32 = 1;
/// Key of bedding's entry in the safetensors `__metadata__` map.
pub const METADATA_KEY: &str = "bedding";

/// Where the training data came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataProvenance {
    /// FNV-1a 64 (hex) of the data file's bytes.
    pub file_fnv1a: String,
    /// Rollout records in the file.
    pub records: u64,
    /// Pairs that passed the filter.
    pub pairs_selected: u64,
    /// Pairs trained on.
    pub pairs_train: u64,
    /// Pairs held out.
    pub pairs_holdout: u64,
    /// Distinct training poses.
    pub poses_train: u64,
    /// Distinct held-out poses.
    pub poses_holdout: u64,
    /// Master seed of the collection (from the data header).
    pub collect_seed: u64,
    /// Configuration hash of the collection (from the data header).
    pub collect_config_hash: String,
}

/// Everything a model file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMetadata {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Always [`MODEL_FORMAT_VERSION`] for files this version writes.
    pub format_version: u32,
    /// Version of bedding that trained the model.
    pub bedding_version: String,
    /// The body part the policy uncovers.
    pub target: Target,
    /// Layer widths, [`LAYER_SIZES`].
    pub architecture: Vec<usize>,
    /// Activation of each layer, [`ACTIVATIONS`].
    pub activations: Vec<Activation>,
    /// The input transform.
    pub normalisation: InputNormalisation,
    /// Names of the 12 inputs, in order ([`OBSERVATION_NAMES`]).
    pub inputs: Vec<String>,
    /// The training hyperparameters.
    pub training: TrainConfig,
    /// Seed of the training (initialisation, split, shuffles).
    pub seed: u64,
    /// The data trained on.
    pub data: DataProvenance,
    /// Training MSE after the last epoch.
    pub final_train_mse: f64,
    /// Held-out MSE after the last epoch, when there was a held-out set.
    pub final_holdout_mse: Option<f64>,
}

impl ModelMetadata {
    /// Metadata of the current format for a network with `normalisation`, filling the fixed fields.
    pub fn new(
        target: Target,
        normalisation: InputNormalisation,
        training: TrainConfig,
        seed: u64,
        data: DataProvenance,
        final_train_mse: f64,
        final_holdout_mse: Option<f64>,
    ) -> ModelMetadata {
        ModelMetadata {
            format: MODEL_FORMAT.to_string(),
            format_version: MODEL_FORMAT_VERSION,
            bedding_version: env!("CARGO_PKG_VERSION").to_string(),
            target,
            architecture: LAYER_SIZES.to_vec(),
            activations: ACTIVATIONS.to_vec(),
            normalisation,
            inputs: OBSERVATION_NAMES.iter().map(|s| s.to_string()).collect(),
            training,
            seed,
            data,
            final_train_mse,
            final_holdout_mse,
        }
    }
}

/// Why a model file was refused (every message is one line).
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The bytes are not a safetensors file at all.
    #[error("not a safetensors file: {0}")]
    NotSafetensors(String),
    /// The file ends early.
    #[error("truncated model file: {0}")]
    Truncated(String),
    /// The metadata is missing, of another program or format version, or inconsistent.
    #[error("model metadata: {0}")]
    Metadata(String),
    /// The tensors are not the network's.
    #[error("model tensors: {0}")]
    Tensors(String),
    /// The model is for another target than requested.
    #[error("the model is for target {model}, not {requested}")]
    WrongTarget {
        /// The model's target.
        model: Target,
        /// The requested target.
        requested: Target,
    },
    /// The network failed.
    #[error("model network: {0}")]
    Mlp(#[from] policy::mlp::MlpError),
}

/// A trained policy: the network and its metadata, consistent by construction.
#[derive(Clone, Debug)]
pub struct Model {
    mlp: Mlp,
    metadata: ModelMetadata,
}

impl Model {
    /// Pairs a network with its metadata; refuses metadata that does not describe this network and format.
    pub fn new(mlp: Mlp, metadata: ModelMetadata) -> Result<Model, ModelError> {
        check_metadata(&metadata)?;
        if &metadata.normalisation != mlp.input() {
            return Err(ModelError::Metadata(
                "normalisation differs from the network's input transform".into(),
            ));
        }
        Ok(Model { mlp, metadata })
    }

    /// The network.
    pub fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The metadata.
    pub fn metadata(&self) -> &ModelMetadata {
        &self.metadata
    }

    /// An error unless the model was trained for `target`.
    pub fn check_target(&self, target: Target) -> Result<(), ModelError> {
        if self.metadata.target == target {
            Ok(())
        } else {
            Err(ModelError::WrongTarget {
                model: self.metadata.target,
                requested: target,
            })
        }
    }

    /// The policy's deterministic action for an observation.
    pub fn act(&self, observation: &Observation) -> Result<Action, ModelError> {
        let y = self.mlp.predict(&observation.0)?;
        // tanh keeps every component in [-1, 1], so this cannot fail for finite weights and inputs.
        Action::new(y).map_err(|e| {
            ModelError::Mlp(policy::mlp::MlpError::Invalid(format!(
                "network output: {e}"
            )))
        })
    }

    /// The model file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let params = self.mlp.parameters()?;
        let mut buffers: Vec<(String, Vec<u8>, Vec<usize>)> = Vec::new();
        for (k, layer) in params.iter().enumerate() {
            let (wname, bname) = TENSOR_NAMES[k];
            buffers.push((
                wname.into(),
                le_bytes(&layer.weight),
                vec![LAYER_SIZES[k + 1], LAYER_SIZES[k]],
            ));
            buffers.push((
                bname.into(),
                le_bytes(&layer.bias),
                vec![LAYER_SIZES[k + 1]],
            ));
        }
        let views = buffers
            .iter()
            .map(|(name, bytes, shape)| {
                TensorView::new(Dtype::F32, shape.clone(), bytes)
                    .map(|v| (name.clone(), v))
                    .map_err(st_internal)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let json = serde_json::to_string(&self.metadata)
            .map_err(|e| ModelError::Metadata(e.to_string()))?;
        let info = Some(HashMap::from([(METADATA_KEY.to_string(), json)]));
        safetensors::tensor::serialize(views, &info).map_err(st_internal)
    }

    /// Parses and checks a model file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model, ModelError> {
        let st = parse_container(bytes)?;
        let metadata = parse_metadata(st.metadata())?;
        let tensors = SafeTensors::deserialize(bytes)
            .map_err(|e| ModelError::NotSafetensors(format!("{e:?}")))?;
        let mut names: Vec<String> = tensors.names().into_iter().cloned().collect();
        names.sort();
        let mut expected: Vec<&str> = TENSOR_NAMES.iter().flat_map(|(w, b)| [*w, *b]).collect();
        expected.sort();
        if names != expected {
            return Err(ModelError::Tensors(format!(
                "expected {}, found {}",
                expected.join(", "),
                names.join(", ")
            )));
        }
        let mut layers = Vec::new();
        for (k, (wname, bname)) in TENSOR_NAMES.iter().enumerate() {
            let (fan_in, fan_out) = (LAYER_SIZES[k], LAYER_SIZES[k + 1]);
            let weight = read_tensor(&tensors, wname, &[fan_out, fan_in])?;
            let bias = read_tensor(&tensors, bname, &[fan_out])?;
            layers.push(LayerParameters { weight, bias });
        }
        let mlp =
            Mlp::from_parameters(&layers, metadata.normalisation.clone()).map_err(|e| match e {
                policy::mlp::MlpError::Invalid(m) => ModelError::Tensors(m),
                other => ModelError::Mlp(other),
            })?;
        Model::new(mlp, metadata)
    }
}

/// The header of a safetensors file, with the container errors turned into one-line messages.
fn parse_container(bytes: &[u8]) -> Result<safetensors::tensor::Metadata, ModelError> {
    if bytes.len() < 8 {
        return Err(ModelError::NotSafetensors(format!(
            "{} bytes, shorter than the 8-byte header length",
            bytes.len()
        )));
    }
    let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes"));
    // A JSON header starts with '{'; anything else is not safetensors, whatever its length field says.
    if bytes.len() > 8 && bytes[8] != b'{' {
        return Err(ModelError::NotSafetensors(
            "the header does not start with '{'".into(),
        ));
    }
    if n > 100_000_000 {
        return Err(ModelError::NotSafetensors(format!(
            "header length {n} is absurd"
        )));
    }
    let n = n as usize;
    if bytes.len() < 8 + n {
        return Err(ModelError::Truncated(format!(
            "the header needs {} bytes, the file has {}",
            8 + n,
            bytes.len()
        )));
    }
    match SafeTensors::read_metadata(bytes) {
        Ok((_, m)) => Ok(m),
        Err(SafeTensorError::MetadataIncompleteBuffer) => Err(ModelError::Truncated(format!(
            "the tensor data does not end at the file's end ({} bytes)",
            bytes.len()
        ))),
        Err(SafeTensorError::InvalidHeader) => {
            Err(ModelError::NotSafetensors("the header is not UTF-8".into()))
        }
        Err(SafeTensorError::InvalidHeaderDeserialization) => Err(ModelError::NotSafetensors(
            "the header is not a valid safetensors JSON header".into(),
        )),
        Err(e) => Err(ModelError::NotSafetensors(format!("{e:?}"))),
    }
}

/// bedding's metadata from the `__metadata__` map, checked.
fn parse_metadata(map: &Option<HashMap<String, String>>) -> Result<ModelMetadata, ModelError> {
    let bad = |m: String| Err(ModelError::Metadata(m));
    let Some(text) = map.as_ref().and_then(|m| m.get(METADATA_KEY)) else {
        return bad(format!(
            "no \"{METADATA_KEY}\" entry in __metadata__ (not a bedding model)"
        ));
    };
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => return bad(format!("not JSON ({e})")),
    };
    match value.get("format").and_then(|f| f.as_str()) {
        Some(MODEL_FORMAT) => {}
        Some(other) => return bad(format!("format is {other:?}, expected {MODEL_FORMAT:?}")),
        None => return bad("no format field".into()),
    }
    match value.get("format_version").and_then(|v| v.as_u64()) {
        Some(v) if v == MODEL_FORMAT_VERSION as u64 => {}
        Some(v) => {
            return bad(format!(
                "format version {v}, this bedding reads version {MODEL_FORMAT_VERSION}: retrain the model with this version"
            ));
        }
        None => return bad("no format_version field".into()),
    }
    let metadata: ModelMetadata = match serde_json::from_value(value) {
        Ok(m) => m,
        Err(e) => return bad(e.to_string()),
    };
    check_metadata(&metadata)?;
    Ok(metadata)
}

fn check_metadata(m: &ModelMetadata) -> Result<(), ModelError> {
    let bad = |s: String| Err(ModelError::Metadata(s));
    if m.format != MODEL_FORMAT || m.format_version != MODEL_FORMAT_VERSION {
        return bad(format!(
            "format {:?} version {}, expected {MODEL_FORMAT:?} version {MODEL_FORMAT_VERSION}",
            m.format, m.format_version
        ));
    }
    if m.architecture != LAYER_SIZES {
        return bad(format!(
            "architecture {:?}, this bedding runs {:?}",
            m.architecture, LAYER_SIZES
        ));
    }
    if m.activations != ACTIVATIONS {
        return bad(format!(
            "activations {:?}, this bedding runs {:?}",
            m.activations, ACTIVATIONS
        ));
    }
    if m.inputs.len() != OBSERVATION_LEN
        || m.inputs.iter().zip(OBSERVATION_NAMES).any(|(a, b)| a != b)
    {
        return bad(format!(
            "inputs {:?} are not the 12 observation components {:?}",
            m.inputs, OBSERVATION_NAMES
        ));
    }
    if let Err(e) = m.normalisation.validate() {
        return bad(e.to_string());
    }
    if let Err(e) = m.training.validate() {
        return bad(e.to_string());
    }
    Ok(())
}

/// One f32 tensor of the expected shape, as values.
fn read_tensor(
    tensors: &SafeTensors<'_>,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>, ModelError> {
    let view = tensors
        .tensor(name)
        .map_err(|e| ModelError::Tensors(format!("{name}: {e:?}")))?;
    if view.dtype() != Dtype::F32 {
        return Err(ModelError::Tensors(format!(
            "{name} is {:?}, expected F32",
            view.dtype()
        )));
    }
    if view.shape() != shape {
        return Err(ModelError::Tensors(format!(
            "{name} has shape {:?}, expected {shape:?}",
            view.shape()
        )));
    }
    // candle's safetensors loader converts the little-endian bytes.
    let t = view
        .load(&Device::Cpu)
        .map_err(|e| ModelError::Tensors(format!("{name}: {e}")))?;
    t.flatten_all()
        .and_then(|t| t.to_vec1::<f32>())
        .map_err(|e| ModelError::Tensors(format!("{name}: {e}")))
}

fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn st_internal(e: SafeTensorError) -> ModelError {
    ModelError::Tensors(format!("{e:?}"))
}

/// Why an observation typed by a user (or read from a robot) was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObservationError {
    /// Not exactly 12 numbers.
    #[error(
        "expected 12 comma-separated numbers (x, y, yaw of right knee, left knee, right elbow, left elbow), got {0}"
    )]
    WrongCount(usize),
    /// A component is not a number.
    #[error("component {index} ({name}) is {text:?}, not a number")]
    NotANumber {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The text.
        text: String,
    },
    /// A component is NaN or infinite.
    #[error("component {index} ({name}) is {value}, not a finite number")]
    NonFinite {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The value.
        value: f32,
    },
    /// A position is far outside the bed, or a yaw outside (-pi, pi] with a small tolerance.
    #[error("component {index} ({name}) is {value}, outside [{min}, {max}]{hint}")]
    OutOfRange {
        /// Zero-based component index.
        index: usize,
        /// Component name.
        name: &'static str,
        /// The value.
        value: f32,
        /// Smallest accepted value.
        min: f32,
        /// Largest accepted value.
        max: f32,
        /// What the limit means.
        hint: &'static str,
    },
}

/// Largest accepted |x| of an observed joint, metres (the mattress is 0.44 m wide each side).
pub const MAX_OBS_ABS_X_M: f32 = 1.0;
/// Largest accepted |y| of an observed joint, metres (the mattress is 1.05 m long each side).
pub const MAX_OBS_ABS_Y_M: f32 = 1.6;
/// Tolerance beyond ±π accepted for a yaw, radians (rounding of a robot's angle estimate).
pub const YAW_TOLERANCE_RAD: f32 = 0.01;

/// Checks an observation: finite, positions within [`MAX_OBS_ABS_X_M`] / [`MAX_OBS_ABS_Y_M`] of the bed centre,
/// yaws within ±(π + [`YAW_TOLERANCE_RAD`]).
pub fn check_observation(values: &[f32]) -> Result<Observation, ObservationError> {
    if values.len() != OBSERVATION_LEN {
        return Err(ObservationError::WrongCount(values.len()));
    }
    for (index, &value) in values.iter().enumerate() {
        let name = OBSERVATION_NAMES[index];
        if !value.is_finite() {
            return Err(ObservationError::NonFinite { index, name, value });
        }
        let (limit, hint) = match index % 3 {
            0 => (MAX_OBS_ABS_X_M, " m: far outside the bed"),
            1 => (MAX_OBS_ABS_Y_M, " m: far outside the bed"),
            _ => (
                std::f32::consts::PI + YAW_TOLERANCE_RAD,
                " rad: a yaw is in (-pi, pi]",
            ),
        };
        if value.abs() > limit {
            return Err(ObservationError::OutOfRange {
                index,
                name,
                value,
                min: -limit,
                max: limit,
                hint,
            });
        }
    }
    Ok(Observation(std::array::from_fn(|i| values[i])))
}

/// Parses `x,y,yaw,...` (12 numbers, spaces allowed) and checks it with [`check_observation`].
pub fn parse_observation(text: &str) -> Result<Observation, ObservationError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != OBSERVATION_LEN {
        return Err(ObservationError::WrongCount(if text.trim().is_empty() {
            0
        } else {
            parts.len()
        }));
    }
    let mut values = Vec::with_capacity(OBSERVATION_LEN);
    for (index, part) in parts.iter().enumerate() {
        let value: f32 = part.parse().map_err(|_| ObservationError::NotANumber {
            index,
            name: OBSERVATION_NAMES[index],
            text: part.to_string(),
        })?;
        values.push(value);
    }
    check_observation(&values)
}
