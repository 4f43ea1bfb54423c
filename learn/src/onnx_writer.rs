//! Writing ONNX models from Rust with tract-onnx's public protobuf types and prost (no Python).

use prost::Message;
use tract_onnx::pb;
use tract_onnx::pb::attribute_proto::AttributeType;
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension};

/// The opset the project's models are written for.
pub const OPSET: i64 = 13;

/// An attribute value.
#[derive(Debug, Clone)]
pub enum Attr {
    /// One integer.
    Int(i64),
    /// Integers.
    Ints(Vec<i64>),
    /// One float.
    Float(f32),
}

/// A tensor dimension: fixed or named (e.g. a batch size chosen at load time).
#[derive(Debug, Clone)]
pub enum Dim {
    /// A fixed size.
    Fixed(i64),
    /// A symbolic size.
    Named(&'static str),
}

/// Builds one graph: float32 inputs, initialisers, nodes, outputs.
#[derive(Debug, Default)]
pub struct GraphBuilder {
    graph: pb::GraphProto,
    doc: String,
}

fn value_info(name: &str, dims: &[Dim]) -> pb::ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| Dimension {
            value: Some(match d {
                Dim::Fixed(n) => dimension::Value::DimValue(*n),
                Dim::Named(s) => dimension::Value::DimParam((*s).to_string()),
            }),
            ..Default::default()
        })
        .collect();
    pb::ValueInfoProto {
        name: name.to_string(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(pb::TensorShapeProto { dim }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

impl GraphBuilder {
    /// A new graph called `name`, described by `doc`.
    pub fn new(name: &str, doc: &str) -> GraphBuilder {
        GraphBuilder {
            graph: pb::GraphProto {
                name: name.to_string(),
                ..Default::default()
            },
            doc: doc.to_string(),
        }
    }

    /// Declares a float32 graph input.
    pub fn input(&mut self, name: &str, dims: &[Dim]) -> &mut Self {
        self.graph.input.push(value_info(name, dims));
        self
    }

    /// Declares a float32 graph output.
    pub fn output(&mut self, name: &str, dims: &[Dim]) -> &mut Self {
        self.graph.output.push(value_info(name, dims));
        self
    }

    /// Adds a float32 constant. Panics if `values` does not fill `dims` (a programming error).
    pub fn constant(&mut self, name: &str, dims: &[usize], values: Vec<f32>) -> String {
        assert_eq!(
            dims.iter().product::<usize>(),
            values.len(),
            "initialiser {name}: {dims:?} vs {} values",
            values.len()
        );
        self.graph.initializer.push(pb::TensorProto {
            name: name.to_string(),
            dims: dims.iter().map(|d| *d as i64).collect(),
            data_type: pb::tensor_proto::DataType::Float as i32,
            float_data: values,
            ..Default::default()
        });
        name.to_string()
    }

    /// Adds an int64 constant (shapes, axes).
    pub fn constant_i64(&mut self, name: &str, values: Vec<i64>) -> String {
        self.graph.initializer.push(pb::TensorProto {
            name: name.to_string(),
            dims: vec![values.len() as i64],
            data_type: pb::tensor_proto::DataType::Int64 as i32,
            int64_data: values,
            ..Default::default()
        });
        name.to_string()
    }

    /// Adds a node; returns the name of its first output.
    pub fn node(
        &mut self,
        op: &str,
        inputs: &[&str],
        outputs: &[&str],
        attrs: &[(&str, Attr)],
    ) -> String {
        let attribute = attrs
            .iter()
            .map(|(name, a)| {
                let mut proto = pb::AttributeProto {
                    name: (*name).to_string(),
                    ..Default::default()
                };
                match a {
                    Attr::Int(i) => {
                        proto.i = *i;
                        proto.r#type = AttributeType::Int as i32;
                    }
                    Attr::Ints(v) => {
                        proto.ints = v.clone();
                        proto.r#type = AttributeType::Ints as i32;
                    }
                    Attr::Float(f) => {
                        proto.f = *f;
                        proto.r#type = AttributeType::Float as i32;
                    }
                }
                proto
            })
            .collect();
        self.graph.node.push(pb::NodeProto {
            op_type: op.to_string(),
            name: format!("{}_{}", op.to_lowercase(), self.graph.node.len()),
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: outputs.iter().map(|s| s.to_string()).collect(),
            attribute,
            ..Default::default()
        });
        outputs[0].to_string()
    }

    /// The finished model, serialised.
    pub fn to_bytes(&self, producer: &str) -> Vec<u8> {
        let model = pb::ModelProto {
            ir_version: 8,
            opset_import: vec![pb::OperatorSetIdProto {
                domain: String::new(),
                version: OPSET,
            }],
            producer_name: producer.to_string(),
            producer_version: env!("CARGO_PKG_VERSION").to_string(),
            doc_string: self.doc.clone(),
            graph: Some(self.graph.clone()),
            ..Default::default()
        };
        model.encode_to_vec()
    }
}
