//! Typed recipes: the field lists of an output or input setup, and encode/decode of the data
//! packages that follow them.

use super::codec::SetupType;
use super::fields::{input_field_type, output_field_type};
use super::types::{FieldType, Value};
use crate::error::{Error, ProtocolError};

/// The fields and types of one recipe, with the byte layout of its data packages.
#[derive(Debug, Clone, PartialEq)]
struct Layout {
    names: Vec<String>,
    types: Vec<FieldType>,
    size: usize,
}

impl Layout {
    fn from_reply(names: &[String], types: &[SetupType]) -> Result<Layout, Error> {
        if names.len() != types.len() {
            return Err(ProtocolError::ValueCount {
                recipe_id: 0,
                expected: names.len(),
                actual: types.len(),
            }
            .into());
        }
        let pick = |want: SetupType| -> Vec<String> {
            names
                .iter()
                .zip(types)
                .filter(|(_, t)| **t == want)
                .map(|(n, _)| n.clone())
                .collect()
        };
        let not_found = pick(SetupType::NotFound);
        if !not_found.is_empty() {
            return Err(Error::NotFound { fields: not_found });
        }
        let in_use = pick(SetupType::InUse);
        if !in_use.is_empty() {
            return Err(Error::InUse { fields: in_use });
        }
        let types: Vec<FieldType> = types
            .iter()
            .filter_map(|t| match t {
                SetupType::Type(t) => Some(*t),
                _ => None,
            })
            .collect();
        Ok(Layout::new(names.to_vec(), types))
    }

    fn new(names: Vec<String>, types: Vec<FieldType>) -> Layout {
        let size = types.iter().map(|t| t.size()).sum();
        Layout { names, types, size }
    }

    fn decode_into(
        &self,
        recipe_id: u8,
        payload: &[u8],
        out: &mut Vec<Value>,
    ) -> Result<(), ProtocolError> {
        if payload.len() != self.size {
            return Err(ProtocolError::DataLength {
                recipe_id,
                expected: self.size,
                actual: payload.len(),
            });
        }
        out.clear();
        let mut off = 0;
        for &t in &self.types {
            let v = payload.get(off..).and_then(|b| Value::decode(t, b)).ok_or(
                ProtocolError::DataLength {
                    recipe_id,
                    expected: self.size,
                    actual: payload.len(),
                },
            )?;
            out.push(v);
            off += t.size();
        }
        Ok(())
    }

    fn encode(
        &self,
        recipe_id: u8,
        values: &[Value],
        out: &mut Vec<u8>,
    ) -> Result<(), ProtocolError> {
        if values.len() != self.types.len() {
            return Err(ProtocolError::ValueCount {
                recipe_id,
                expected: self.types.len(),
                actual: values.len(),
            });
        }
        for ((v, t), n) in values.iter().zip(&self.types).zip(&self.names) {
            if v.field_type() != *t {
                return Err(ProtocolError::TypeMismatch {
                    name: n.clone(),
                    expected: *t,
                    actual: v.field_type(),
                });
            }
        }
        out.reserve(self.size);
        values.iter().for_each(|v| v.encode(out));
        Ok(())
    }

    fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// The output recipe the controller streams (one per connection; a new setup replaces it).
///
/// # Examples
/// ```
/// use ur_rtde::protocol::{OutputRecipe, Value};
/// let recipe = OutputRecipe::for_names(1, &["timestamp", "actual_q"], 500.0)?;
/// let values = [Value::Double(1.5), Value::Vector6d([0.0, -1.57, 1.57, 0.0, 1.57, 0.0])];
/// let payload = recipe.encode(&values)?;
/// assert_eq!(payload.len(), 8 + 48);
/// assert_eq!(recipe.decode(&payload)?, values);
/// assert_eq!(recipe.index_of("actual_q"), Some(1));
/// # Ok::<(), ur_rtde::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OutputRecipe {
    /// Recipe id (v2; 0 in v1).
    pub id: u8,
    /// Output frequency asked for.
    pub frequency_hz: f64,
    layout: Layout,
}

impl OutputRecipe {
    /// A recipe from a setup reply; `NOT_FOUND` fields give [`Error::NotFound`] naming them.
    pub fn from_reply(
        id: u8,
        names: &[String],
        types: &[SetupType],
        frequency_hz: f64,
    ) -> Result<OutputRecipe, Error> {
        Ok(OutputRecipe {
            id,
            frequency_hz,
            layout: Layout::from_reply(names, types)?,
        })
    }

    /// A recipe from the field table (what the controller would answer).
    pub fn for_names(id: u8, names: &[&str], frequency_hz: f64) -> Result<OutputRecipe, Error> {
        let owned: Vec<String> = names.iter().map(|s| (*s).to_owned()).collect();
        let types: Vec<SetupType> = names
            .iter()
            .map(|n| output_field_type(n).map_or(SetupType::NotFound, SetupType::Type))
            .collect();
        OutputRecipe::from_reply(id, &owned, &types, frequency_hz)
    }

    /// Field names in order.
    pub fn names(&self) -> &[String] {
        &self.layout.names
    }

    /// Field types in order.
    pub fn types(&self) -> &[FieldType] {
        &self.layout.types
    }

    /// Payload size of one data package (without the recipe id byte).
    pub fn payload_len(&self) -> usize {
        self.layout.size
    }

    /// Position of a field.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.layout.index_of(name)
    }

    /// Decodes a data package payload (without the recipe id).
    pub fn decode(&self, payload: &[u8]) -> Result<Vec<Value>, ProtocolError> {
        let mut out = Vec::with_capacity(self.layout.types.len());
        self.decode_into(payload, &mut out)?;
        Ok(out)
    }

    /// Decodes into a reused vector (no allocation once it has grown).
    pub fn decode_into(&self, payload: &[u8], out: &mut Vec<Value>) -> Result<(), ProtocolError> {
        self.layout.decode_into(self.id, payload, out)
    }

    /// Encodes values in recipe order (the controller's side).
    pub fn encode(&self, values: &[Value]) -> Result<Vec<u8>, ProtocolError> {
        let mut out = Vec::new();
        self.encode_into(values, &mut out)?;
        Ok(out)
    }

    /// Appends the encoded values to `out`.
    pub fn encode_into(&self, values: &[Value], out: &mut Vec<u8>) -> Result<(), ProtocolError> {
        self.layout.encode(self.id, values, out)
    }
}

/// An input recipe: fields the client writes.
///
/// # Examples
/// ```
/// use ur_rtde::protocol::{InputRecipe, Value};
/// let recipe = InputRecipe::for_names(1, &["input_int_register_24", "input_double_register_24"])?;
/// let payload = recipe.encode(&[Value::Int32(7), Value::Double(0.5)])?;
/// assert_eq!(payload.len(), 12);
/// assert!(recipe.encode(&[Value::Double(7.0), Value::Double(0.5)]).is_err());
/// # Ok::<(), ur_rtde::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct InputRecipe {
    /// Recipe id (1..=255).
    pub id: u8,
    layout: Layout,
}

impl InputRecipe {
    /// A recipe from a setup reply; `NOT_FOUND`/`IN_USE` give typed errors naming the fields.
    pub fn from_reply(id: u8, names: &[String], types: &[SetupType]) -> Result<InputRecipe, Error> {
        Ok(InputRecipe {
            id,
            layout: Layout::from_reply(names, types)?,
        })
    }

    /// A recipe from the field table.
    pub fn for_names(id: u8, names: &[&str]) -> Result<InputRecipe, Error> {
        let owned: Vec<String> = names.iter().map(|s| (*s).to_owned()).collect();
        let types: Vec<SetupType> = names
            .iter()
            .map(|n| input_field_type(n).map_or(SetupType::NotFound, SetupType::Type))
            .collect();
        InputRecipe::from_reply(id, &owned, &types)
    }

    /// Field names in order.
    pub fn names(&self) -> &[String] {
        &self.layout.names
    }

    /// Field types in order.
    pub fn types(&self) -> &[FieldType] {
        &self.layout.types
    }

    /// Payload size (without the recipe id byte).
    pub fn payload_len(&self) -> usize {
        self.layout.size
    }

    /// Position of a field.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.layout.index_of(name)
    }

    /// Encodes values in recipe order, checking count and types.
    pub fn encode(&self, values: &[Value]) -> Result<Vec<u8>, ProtocolError> {
        let mut out = Vec::new();
        self.layout.encode(self.id, values, &mut out)?;
        Ok(out)
    }

    /// Decodes an input data package payload (the controller's side).
    pub fn decode(&self, payload: &[u8]) -> Result<Vec<Value>, ProtocolError> {
        let mut out = Vec::with_capacity(self.layout.types.len());
        self.layout.decode_into(self.id, payload, &mut out)?;
        Ok(out)
    }
}
