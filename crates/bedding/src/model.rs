//! Model files of the supervised learner: the [`Mlp`] weights as one `.safetensors` file with bedding's metadata
//! in the header.
//!
//! Layout (the safetensors container of [`crate::model_codec`], the one codec): six f32 tensors named as
//! PyTorch's `nn.Sequential` state dict ([`TENSOR_NAMES`]), and in the header's `__metadata__` map one entry,
//! [`METADATA_KEY`](crate::model_codec::METADATA_KEY), holding [`ModelMetadata`] as a JSON string. So
//! `safetensors.torch.load_file(path)` gives a state dict for
//! `nn.Sequential(nn.Linear(12, 32), nn.ReLU(), nn.Linear(32, 32), nn.ReLU(), nn.Linear(32, 4), nn.Tanh())`.
//!
//! A target-conditioned model ([`ModelMetadata::conditioned`]) serves several targets with one network: its input is
//! the 12 observation numbers followed by a one-hot of the target over [`Target::ALL`] in code order (28 inputs,
//! named in `inputs`), the metadata lists the targets it was trained on, and its provenance lists every data file
//! ([`DataProvenance::files`]). Both fields are left out of a per-target model's file, so per-target files keep
//! their bytes.
//!
//! [`Model::from_bytes`] checks everything and refuses a file with a one-line [`ModelError`]: not safetensors,
//! truncated, missing or foreign metadata, another format version, wrong tensor names, types or shapes,
//! non-finite weights. This module does no I/O: the caller reads and writes the bytes (atomically).

use human::Target;
use serde::{Deserialize, Serialize};
use task::{Action, ActionSpace, OBSERVATION_LEN, OBSERVATION_NAMES, Observation};

use crate::model_codec::{CodecError, Container, TensorRef};

use policy::mlp::{
    ACTIVATIONS, Activation, INPUT_DIM, InputNormalisation, LAYER_SIZES, LayerParameters, Mlp,
    TENSOR_NAMES, layer_sizes_with,
};
use policy::supervised::TrainConfig;

/// The `format` field of the metadata.
pub const MODEL_FORMAT: &str = "bedding-mlp";
/// Version of the model file layout; bump it when a field or tensor changes meaning.
pub const MODEL_FORMAT_VERSION: u32 = 1;

/// Width of a conditioned model's one-hot: one input per target of [`Target::ALL`].
pub const ONE_HOT_LEN: usize = Target::ALL.len();
/// Width of a conditioned model's input: the observation, then the one-hot.
pub const CONDITIONED_INPUT_LEN: usize = OBSERVATION_LEN + ONE_HOT_LEN;

/// The one-hot of `target` a conditioned model reads after the observation: 1 at the target's code, 0 elsewhere
/// ([`Target::ALL`] order).
pub fn one_hot(target: Target) -> Vec<f32> {
    Target::ALL
        .iter()
        .map(|&t| if t == target { 1.0 } else { 0.0 })
        .collect()
}

/// Names of a conditioned model's 28 inputs: [`OBSERVATION_NAMES`], then `target=<name>` for each target of
/// [`Target::ALL`] in code order.
pub fn conditioned_input_names() -> Vec<String> {
    OBSERVATION_NAMES
        .iter()
        .map(|s| s.to_string())
        .chain(Target::ALL.iter().map(|t| format!("target={t}")))
        .collect()
}

/// What a target-conditioned model was trained for.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conditioning {
    /// The targets of its training data, distinct, in code order; it acts only for these.
    pub targets: Vec<Target>,
}

/// One data file of a model trained on several ([`DataProvenance::files`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataFile {
    /// The file's path as given to the training.
    pub name: String,
    /// The target of the file's collection (from its header).
    pub target: Target,
    /// FNV-1a 64 (hex) of the file's bytes.
    pub file_fnv1a: String,
    /// Rollout records in the file.
    pub records: u64,
    /// Pairs of the file that passed the filter.
    pub pairs_selected: u64,
    /// Of those, pairs trained on.
    pub pairs_train: u64,
    /// Of those, pairs held out.
    pub pairs_holdout: u64,
    /// Distinct training poses of the file.
    pub poses_train: u64,
    /// Distinct held-out poses of the file.
    pub poses_holdout: u64,
    /// Master seed of the file's collection.
    pub collect_seed: u64,
    /// Configuration hash of the file's collection.
    pub collect_config_hash: String,
}

/// Where the training data came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataProvenance {
    /// FNV-1a 64 (hex) of the data file's bytes (several files: of their bytes one after the other, in the
    /// order given).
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
    /// Every data file, in the order given, when the model was trained on several (the counts above are then
    /// their sums, and the seed and hash the first file's); empty, and left out of the file, for one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<DataFile>,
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
    /// The body part the policy uncovers (a conditioned model: the first of its trained targets).
    pub target: Target,
    /// The space of the actions the network outputs (its last layer is this space's dimension wide). Left out
    /// of the file for `pull`, so files written before action spaces existed read as `pull` and pull models
    /// keep their bytes.
    #[serde(default, skip_serializing_if = "ActionSpace::is_pull")]
    pub action_space: ActionSpace,
    /// A target-conditioned model: the targets it was trained on. Left out of the file for a per-target model
    /// (which keeps its bytes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conditioned: Option<Conditioning>,
    /// Layer widths, [`layer_sizes`](policy::mlp::layer_sizes) of the action space's dimension ([`LAYER_SIZES`] for a pull; a conditioned
    /// model's first is [`CONDITIONED_INPUT_LEN`]).
    pub architecture: Vec<usize>,
    /// Activation of each layer, [`ACTIVATIONS`].
    pub activations: Vec<Activation>,
    /// The input transform.
    pub normalisation: InputNormalisation,
    /// Names of the inputs, in order: the 12 of [`OBSERVATION_NAMES`], and for a conditioned model the 16 of the
    /// one-hot ([`conditioned_input_names`]).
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
            conditioned: None,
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
        let m = ModelMetadata {
            action_space: space,
            ..self
        };
        ModelMetadata {
            architecture: m.expected_architecture().to_vec(),
            ..m
        }
    }

    /// The same metadata for a target-conditioned network trained on `targets` (put in code order, repeats
    /// dropped): its input the observation and the one-hot, `target` the first of them.
    pub fn conditioned_on(self, targets: &[Target]) -> ModelMetadata {
        let targets: Vec<Target> = Target::ALL
            .into_iter()
            .filter(|t| targets.contains(t))
            .collect();
        let m = ModelMetadata {
            target: targets.first().copied().unwrap_or(self.target),
            conditioned: Some(Conditioning { targets }),
            inputs: conditioned_input_names(),
            ..self
        };
        ModelMetadata {
            architecture: m.expected_architecture().to_vec(),
            ..m
        }
    }

    /// Width of the network's input: 12, or [`CONDITIONED_INPUT_LEN`] for a conditioned model.
    pub fn input_width(&self) -> usize {
        if self.conditioned.is_some() {
            CONDITIONED_INPUT_LEN
        } else {
            INPUT_DIM
        }
    }

    /// The targets the model acts for: its one target, or a conditioned model's trained targets.
    pub fn trained_targets(&self) -> Vec<Target> {
        match &self.conditioned {
            Some(c) => c.targets.clone(),
            None => vec![self.target],
        }
    }

    fn expected_architecture(&self) -> [usize; 4] {
        layer_sizes_with(self.input_width(), self.action_space.dim())
    }

    fn expected_inputs(&self) -> Vec<String> {
        if self.conditioned.is_some() {
            conditioned_input_names()
        } else {
            OBSERVATION_NAMES.iter().map(|s| s.to_string()).collect()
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
    /// A conditioned model was asked for a target it was not trained on.
    #[error("the conditioned model was trained for {}, not {requested}", target_list(.trained))]
    NotTrainedFor {
        /// Its trained targets.
        trained: Vec<Target>,
        /// The requested target.
        requested: Target,
    },
    /// A conditioned model was asked to act without a target.
    #[error("the conditioned model needs a target (one of {})", target_list(.trained))]
    NeedsTarget {
        /// Its trained targets.
        trained: Vec<Target>,
    },
    /// The network failed.
    #[error("model network: {0}")]
    Mlp(#[from] policy::mlp::MlpError),
}

/// The targets as `a, b, c` for messages.
pub fn target_list(targets: &[Target]) -> String {
    targets
        .iter()
        .map(|t| t.name())
        .collect::<Vec<_>>()
        .join(", ")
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
        if mlp.inputs() != metadata.input_width() {
            return Err(model_file_error(
                CodecError::Metadata,
                format!(
                    "the network reads {} inputs, the metadata describes {}",
                    mlp.inputs(),
                    metadata.input_width()
                ),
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

    /// Whether the model is target-conditioned (one network for several targets).
    pub fn is_conditioned(&self) -> bool {
        self.metadata.conditioned.is_some()
    }

    /// An error unless the model was trained for `target` (a conditioned model: among its trained targets).
    pub fn check_target(&self, target: Target) -> Result<(), ModelError> {
        match &self.metadata.conditioned {
            Some(c) if c.targets.contains(&target) => Ok(()),
            Some(c) => Err(ModelError::NotTrainedFor {
                trained: c.targets.clone(),
                requested: target,
            }),
            None if self.metadata.target == target => Ok(()),
            None => Err(ModelError::WrongTarget {
                model: self.metadata.target,
                requested: target,
            }),
        }
    }

    /// The policy's deterministic action for an observation (a per-target model; a conditioned one needs its
    /// target, [`Model::act_for`]).
    pub fn act(&self, observation: &Observation) -> Result<Action, ModelError> {
        if let Some(c) = &self.metadata.conditioned {
            return Err(ModelError::NeedsTarget {
                trained: c.targets.clone(),
            });
        }
        self.output_action(self.mlp.predict(&observation.0)?)
    }

    /// The policy's deterministic action for an observation when uncovering `target`: a conditioned model reads the
    /// target's one-hot after the observation; a per-target model refuses another target than its own.
    pub fn act_for(&self, target: Target, observation: &Observation) -> Result<Action, ModelError> {
        self.check_target(target)?;
        if self.is_conditioned() {
            self.output_action(self.mlp.predict_with(&observation.0, &one_hot(target))?)
        } else {
            self.act(observation)
        }
    }

    fn output_action(&self, y: Vec<f32>) -> Result<Action, ModelError> {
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
        let sizes = self.metadata.expected_architecture();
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
        let sizes = metadata.expected_architecture();
        let mut layers = Vec::new();
        for (k, (wname, bname)) in TENSOR_NAMES.iter().enumerate() {
            let (fan_in, fan_out) = (sizes[k], sizes[k + 1]);
            let weight = container.tensor(wname, &[fan_out, fan_in])?;
            let bias = container.tensor(bname, &[fan_out])?;
            layers.push(LayerParameters { weight, bias });
        }
        let mlp = Mlp::from_parameters_with_inputs(
            &layers,
            metadata.normalisation.clone(),
            metadata.input_width(),
            outputs,
        )
        .map_err(|e| match e {
            policy::mlp::MlpError::Invalid(m) => model_file_error(CodecError::Tensors, m),
            other => ModelError::Mlp(other),
        })?;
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
    let sizes = m.expected_architecture();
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
    if let Some(c) = &m.conditioned {
        let ordered: Vec<Target> = Target::ALL
            .into_iter()
            .filter(|t| c.targets.contains(t))
            .collect();
        if c.targets.is_empty() || ordered != c.targets {
            return bad(format!(
                "conditioned targets [{}] are not distinct targets in code order",
                target_list(&c.targets)
            ));
        }
        if m.target != c.targets[0] {
            return bad(format!(
                "target {} of a conditioned model is not its first trained target {}",
                m.target, c.targets[0]
            ));
        }
        if m.inputs != conditioned_input_names() {
            return bad(format!(
                "inputs {:?} are not the 12 observation components and the {ONE_HOT_LEN} of the target one-hot",
                m.inputs
            ));
        }
    } else if m.inputs != m.expected_inputs() {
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
