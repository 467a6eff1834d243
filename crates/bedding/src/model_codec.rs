//! The one safetensors codec of bedding's model files (the MLP's [`crate::model`] and PPO's [`crate::ppo_model`]).
//!
//! A safetensors file is an 8-byte little-endian header length, a JSON header naming each tensor's dtype, shape
//! and byte range, then the raw tensor data. bedding writes only little-endian f32 tensors, and puts its own
//! metadata, a JSON object with at least `format` and `format_version`, as one string in the header's
//! `__metadata__` map under [`METADATA_KEY`]. Encoding goes through the `safetensors` crate, which orders the
//! tensors by dtype and name, so the bytes depend only on the tensors and the metadata.
//!
//! [`Container::parse`] refuses a file with a one-line [`CodecError`] (not safetensors, truncated, no bedding
//! metadata); [`Container::tensor`] refuses a tensor of another dtype or shape. Each model format checks its own
//! metadata and tensor names on top. No I/O here: the caller reads and writes the bytes.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, SafeTensorError, SafeTensors, TensorView};

/// Key of bedding's entry in the safetensors `__metadata__` map.
pub const METADATA_KEY: &str = "bedding";

/// Largest header length accepted, bytes: a model header is a few kilobytes; a larger length field is garbage.
const MAX_HEADER_BYTES: u64 = 100_000_000;

/// Why a model file was refused at the container level (every message is one line).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CodecError {
    /// The bytes are not a safetensors file at all.
    #[error("not a safetensors file: {0}")]
    NotSafetensors(String),
    /// The file ends early.
    #[error("truncated model file: {0}")]
    Truncated(String),
    /// bedding's metadata entry is missing.
    #[error("model metadata: {0}")]
    Metadata(String),
    /// A tensor is missing, or of another dtype or shape.
    #[error("model tensors: {0}")]
    Tensors(String),
}

/// Every tensor of a file by name: (shape, row-major values), the form `policy::ppo::Actor::from_named` takes.
pub type NamedTensors = HashMap<String, (Vec<usize>, Vec<f32>)>;

/// One named f32 tensor to write: row-major values of `shape`.
#[derive(Clone, Copy, Debug)]
pub struct TensorRef<'a> {
    /// Tensor name (for example `0.weight`).
    pub name: &'a str,
    /// Dimensions; their product is `values.len()`.
    pub shape: &'a [usize],
    /// Row-major values.
    pub values: &'a [f32],
}

/// The bytes of a model file: `tensors` as little-endian f32, and `metadata_json` under [`METADATA_KEY`].
pub fn encode(tensors: &[TensorRef<'_>], metadata_json: String) -> Result<Vec<u8>, CodecError> {
    let bytes: Vec<Vec<u8>> = tensors
        .iter()
        .map(|t| t.values.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    let views = tensors
        .iter()
        .zip(&bytes)
        .map(|(t, b)| {
            TensorView::new(Dtype::F32, t.shape.to_vec(), b)
                .map(|v| (t.name.to_string(), v))
                .map_err(|e| CodecError::Tensors(format!("{}: {e:?}", t.name)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let info = Some(HashMap::from([(METADATA_KEY.to_string(), metadata_json)]));
    safetensors::tensor::serialize(views, &info).map_err(|e| CodecError::Tensors(format!("{e:?}")))
}

/// A parsed model file: bedding's metadata text and the tensors, borrowed from the bytes.
pub struct Container<'a> {
    metadata_json: String,
    tensors: SafeTensors<'a>,
}

impl<'a> Container<'a> {
    /// Checks the container and finds bedding's metadata entry.
    pub fn parse(bytes: &'a [u8]) -> Result<Container<'a>, CodecError> {
        let header = read_header(bytes)?;
        let Some(metadata_json) = header
            .metadata()
            .as_ref()
            .and_then(|m| m.get(METADATA_KEY))
            .cloned()
        else {
            return Err(CodecError::Metadata(format!(
                "no \"{METADATA_KEY}\" entry in __metadata__ (not a bedding model)"
            )));
        };
        let tensors = SafeTensors::deserialize(bytes)
            .map_err(|e| CodecError::NotSafetensors(format!("{e:?}")))?;
        Ok(Container {
            metadata_json,
            tensors,
        })
    }

    /// bedding's metadata, a JSON text.
    pub fn metadata_json(&self) -> &str {
        &self.metadata_json
    }

    /// The tensor names, sorted.
    pub fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.tensors.names().into_iter().cloned().collect();
        names.sort();
        names
    }

    /// The values of f32 tensor `name`, which must have `shape`.
    pub fn tensor(&self, name: &str, shape: &[usize]) -> Result<Vec<f32>, CodecError> {
        let (found, values) = self.any_shape(name)?;
        if found != shape {
            return Err(CodecError::Tensors(format!(
                "{name} has shape {found:?}, expected {shape:?}"
            )));
        }
        Ok(values)
    }

    /// Every tensor as (shape, values); an error names the first tensor that is not f32.
    pub fn all_tensors(&self) -> Result<NamedTensors, CodecError> {
        self.names()
            .into_iter()
            .map(|name| self.any_shape(&name).map(|t| (name, t)))
            .collect()
    }

    fn any_shape(&self, name: &str) -> Result<(Vec<usize>, Vec<f32>), CodecError> {
        let view = self
            .tensors
            .tensor(name)
            .map_err(|e| CodecError::Tensors(format!("{name}: {e:?}")))?;
        if view.dtype() != Dtype::F32 {
            return Err(CodecError::Tensors(format!(
                "{name} is {:?}, expected F32",
                view.dtype()
            )));
        }
        // The safetensors format stores little-endian values; `deserialize` checked the byte range's length.
        let values = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok((view.shape().to_vec(), values))
    }
}

/// The `format` field of bedding's metadata, when the bytes are a safetensors file that has one (so a loader can
/// pick the model format before parsing it).
pub fn metadata_format(bytes: &[u8]) -> Option<String> {
    let header = read_header(bytes).ok()?;
    let text = header.metadata().as_ref()?.get(METADATA_KEY)?;
    let value: serde_json::Value = serde_json::from_str(text).ok()?;
    value.get("format")?.as_str().map(str::to_string)
}

/// The header of a safetensors file, with the container errors turned into one-line messages.
fn read_header(bytes: &[u8]) -> Result<safetensors::tensor::Metadata, CodecError> {
    if bytes.len() < 8 {
        return Err(CodecError::NotSafetensors(format!(
            "{} bytes, shorter than the 8-byte header length",
            bytes.len()
        )));
    }
    let mut length = [0u8; 8];
    length.copy_from_slice(&bytes[..8]);
    let n = u64::from_le_bytes(length);
    // A JSON header starts with '{'; anything else is not safetensors, whatever its length field says.
    if bytes.len() > 8 && bytes[8] != b'{' {
        return Err(CodecError::NotSafetensors(
            "the header does not start with '{'".into(),
        ));
    }
    if n > MAX_HEADER_BYTES {
        return Err(CodecError::NotSafetensors(format!(
            "header length {n} is absurd"
        )));
    }
    let needed = 8 + n as usize;
    if bytes.len() < needed {
        return Err(CodecError::Truncated(format!(
            "the header needs {needed} bytes, the file has {}",
            bytes.len()
        )));
    }
    match SafeTensors::read_metadata(bytes) {
        Ok((_, m)) => Ok(m),
        Err(SafeTensorError::MetadataIncompleteBuffer) => Err(CodecError::Truncated(format!(
            "the tensor data does not end at the file's end ({} bytes)",
            bytes.len()
        ))),
        Err(SafeTensorError::InvalidHeader) => {
            Err(CodecError::NotSafetensors("the header is not UTF-8".into()))
        }
        Err(SafeTensorError::InvalidHeaderDeserialization) => Err(CodecError::NotSafetensors(
            "the header is not a valid safetensors JSON header".into(),
        )),
        Err(e) => Err(CodecError::NotSafetensors(format!("{e:?}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<u8> {
        let w = [1.0f32, -2.5, 3.25, 0.0, 1e-7, -0.0];
        let b = [0.5f32, -0.5];
        encode(
            &[
                TensorRef {
                    name: "0.weight",
                    shape: &[2, 3],
                    values: &w,
                },
                TensorRef {
                    name: "0.bias",
                    shape: &[2],
                    values: &b,
                },
            ],
            r#"{"format":"test","format_version":1}"#.into(),
        )
        .unwrap()
    }

    #[test]
    fn encoded_tensors_decode_to_the_same_bits() {
        let bytes = sample();
        let c = Container::parse(&bytes).unwrap();
        assert_eq!(c.names(), ["0.bias", "0.weight"]);
        let w = c.tensor("0.weight", &[2, 3]).unwrap();
        let bits: Vec<u32> = w.iter().map(|x| x.to_bits()).collect();
        let expected: Vec<u32> = [1.0f32, -2.5, 3.25, 0.0, 1e-7, -0.0]
            .iter()
            .map(|x| x.to_bits())
            .collect();
        assert_eq!(bits, expected);
        assert_eq!(
            c.all_tensors().unwrap()["0.bias"],
            (vec![2], vec![0.5, -0.5])
        );
        assert_eq!(c.metadata_json(), r#"{"format":"test","format_version":1}"#);
        assert_eq!(metadata_format(&bytes).as_deref(), Some("test"));
    }

    #[test]
    fn a_wrong_shape_is_named() {
        let bytes = sample();
        let c = Container::parse(&bytes).unwrap();
        assert_eq!(
            c.tensor("0.weight", &[3, 2]).unwrap_err().to_string(),
            "model tensors: 0.weight has shape [2, 3], expected [3, 2]"
        );
        assert!(c.tensor("1.weight", &[2]).is_err());
    }

    #[test]
    fn every_truncation_is_refused_with_one_line() {
        let bytes = sample();
        for n in 0..bytes.len() {
            let e = Container::parse(&bytes[..n])
                .err()
                .expect("a prefix is refused");
            assert!(!e.to_string().contains('\n'), "{e}");
        }
        assert_eq!(metadata_format(&bytes[..10]), None);
    }

    #[test]
    fn a_file_without_bedding_metadata_is_refused() {
        let views: Vec<(String, TensorView<'_>)> = Vec::new();
        let bytes = safetensors::tensor::serialize(views, &None).unwrap();
        assert_eq!(
            Container::parse(&bytes).err().unwrap().to_string(),
            "model metadata: no \"bedding\" entry in __metadata__ (not a bedding model)"
        );
        assert_eq!(metadata_format(&bytes), None);
    }
}
