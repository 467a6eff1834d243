//! Model files of the supervised learner: the [`Mlp`] weights as one `.safetensors` file with bedding's metadata
//! in the header.
//!
//! Layout (the safetensors container of [`crate::model_codec`], the one codec): six f32 tensors named as
//! PyTorch's `nn.Sequential` state dict ([`TENSOR_NAMES`]), and in the header's `__metadata__` map one entry,
//! [`METADATA_KEY`](crate::model_codec::METADATA_KEY), holding [`ModelMetadata`] as a JSON string. So
//! `safetensors.torch.load_file(path)` gives a state dict for
//! `nn.Sequential(nn.Linear(12, 32), nn.ReLU(), nn.Linear(32, 32), nn.ReLU(), nn.Linear(32, 4), nn.Tanh())`.
//!
//! [`Model::from_bytes`] checks everything and refuses a file with a one-line [`ModelError`]: not safetensors,
//! truncated, missing or foreign metadata, another format version, wrong tensor names, types or shapes,
//! non-finite weights. This module does no I/O: the caller reads and writes the bytes (atomically).

use human::Target;
use serde::{Deserialize, Serialize};
use task::{Action, ActionSpace, OBSERVATION_LEN, OBSERVATION_NAMES, Observation};

use crate::model_codec::{CodecError, Container, TensorRef};

use policy::mlp::{
    ACTIVATIONS, Activation, InputNormalisation, LAYER_SIZES, LayerParameters, Mlp, TENSOR_NAMES,
    layer_sizes,
};
use policy::supervised::TrainConfig;

/// The `format` field of the metadata.
pub const MODEL_FORMAT: &str = "bedding-mlp";
/// Version of the model file layout; bump it when a field or tensor changes meaning.
pub const MODEL_FORMAT_VERSION: u32 = 1;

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
    /// The space of the actions the network outputs (its last layer is this space's dimension wide). Left out
    /// of the file for `pull`, so files written before action spaces existed read as `pull` and pull models
    /// keep their bytes.
    #[serde(default, skip_serializing_if = "ActionSpace::is_pull")]
    pub action_space: ActionSpace,
    /// Layer widths, [`layer_sizes`] of the action space's dimension ([`LAYER_SIZES`] for a pull).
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
            action_space: ActionSpace::Pull,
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

    /// The same metadata for a network acting in `space` (its output layer [`ActionSpace::dim`] wide).
    pub fn in_space(self, space: ActionSpace) -> ModelMetadata {
        ModelMetadata {
            action_space: space,
            architecture: layer_sizes(space.dim()).to_vec(),
            ..self
        }
    }
}

/// Why a model file was refused (every message is one line).
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// Not a model file of this format: the container, the metadata or the tensors ([`CodecError`]).
    #[error(transparent)]
    File(#[from] CodecError),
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
            return Err(model_file_error(
                CodecError::Metadata,
                "normalisation differs from the network's input transform".into(),
            ));
        }
        if mlp.outputs() != metadata.action_space.dim() {
            return Err(model_file_error(
                CodecError::Metadata,
                format!(
                    "the network has {} outputs, action space {} has {}",
                    mlp.outputs(),
                    metadata.action_space,
                    metadata.action_space.dim()
                ),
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
        Action::in_space(self.metadata.action_space, &y).map_err(|e| {
            ModelError::Mlp(policy::mlp::MlpError::Invalid(format!(
                "network output: {e}"
            )))
        })
    }

    /// The model file's bytes (through the one codec, [`crate::model_codec`]).
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let params = self.mlp.parameters()?;
        let sizes = layer_sizes(self.metadata.action_space.dim());
        let shapes: Vec<([usize; 2], [usize; 1])> = (0..params.len())
            .map(|k| ([sizes[k + 1], sizes[k]], [sizes[k + 1]]))
            .collect();
        let mut tensors = Vec::new();
        for (k, layer) in params.iter().enumerate() {
            let (wname, bname) = TENSOR_NAMES[k];
            tensors.push(TensorRef {
                name: wname,
                shape: &shapes[k].0,
                values: &layer.weight,
            });
            tensors.push(TensorRef {
                name: bname,
                shape: &shapes[k].1,
                values: &layer.bias,
            });
        }
        let json = serde_json::to_string(&self.metadata)
            .map_err(|e| model_file_error(CodecError::Metadata, e.to_string()))?;
        Ok(crate::model_codec::encode(&tensors, json)?)
    }

    /// Parses and checks a model file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model, ModelError> {
        let container = Container::parse(bytes)?;
        let metadata = parse_metadata(container.metadata_json())?;
        let names = container.names();
        let mut expected: Vec<&str> = TENSOR_NAMES.iter().flat_map(|(w, b)| [*w, *b]).collect();
        expected.sort();
        if names != expected {
            return Err(model_file_error(
                CodecError::Tensors,
                format!(
                    "expected {}, found {}",
                    expected.join(", "),
                    names.join(", ")
                ),
            ));
        }
        let outputs = metadata.action_space.dim();
        let sizes = layer_sizes(outputs);
        let mut layers = Vec::new();
        for (k, (wname, bname)) in TENSOR_NAMES.iter().enumerate() {
            let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
            let weight = container.tensor(wname, &[fan_out, fan_in])?;
            let bias = container.tensor(bname, &[fan_out])?;
            layers.push(LayerParameters { weight, bias });
        }
        let mlp = Mlp::from_parameters(&layers, metadata.normalisation.clone(), outputs).map_err(
            |e| match e {
                policy::mlp::MlpError::Invalid(m) => model_file_error(CodecError::Tensors, m),
                other => ModelError::Mlp(other),
            },
        )?;
        Model::new(mlp, metadata)
    }
}

/// bedding's metadata (the JSON text of the `__metadata__` entry [`METADATA_KEY`](crate::model_codec::METADATA_KEY)), checked.
fn parse_metadata(text: &str) -> Result<ModelMetadata, ModelError> {
    let bad = |m: String| Err(model_file_error(CodecError::Metadata, m));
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
    let bad = |s: String| Err(model_file_error(CodecError::Metadata, s));
    if m.format != MODEL_FORMAT || m.format_version != MODEL_FORMAT_VERSION {
        return bad(format!(
            "format {:?} version {}, expected {MODEL_FORMAT:?} version {MODEL_FORMAT_VERSION}",
            m.format, m.format_version
        ));
    }
    let sizes = layer_sizes(m.action_space.dim());
    if m.architecture != sizes {
        return bad(format!(
            "architecture {:?}, this bedding runs {:?} for action space {}",
            m.architecture, sizes, m.action_space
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

/// A refusal of this format's metadata or tensors, as the codec's kind of error (`CodecError::Metadata`, ...).
fn model_file_error(kind: fn(String) -> CodecError, message: String) -> ModelError {
    ModelError::File(kind(message))
}
