//! A recurrent policy from an ONNX file, served by tract. The contract (SPEC 8, issue 5): inputs `obs`
//! [1, 4] float32 (cursor x, y, decoded vx, vy), `h_in` [1, 1, H] and `c_in` [1, 1, H]; outputs `action`
//! [1, A] in [-1, 1] (the deterministic mean), `h_out` and `c_out` [1, 1, H]. H is read from the model;
//! inputs and outputs are found by name, so their order in the file does not matter.

use std::path::Path;

use tract_onnx::prelude::*;

use crate::copilot::{Copilot, CopilotError, Observation};

fn model_err(e: impl std::fmt::Display) -> CopilotError {
    CopilotError::Model(e.to_string())
}

/// Input names of the contract, in the order the runner feeds them.
pub const INPUTS: [&str; 3] = ["obs", "h_in", "c_in"];
/// Output names of the contract, in the order the runner reads them.
pub const OUTPUTS: [&str; 3] = ["action", "h_out", "c_out"];

/// An ONNX policy and its LSTM state.
pub struct OnnxPolicy {
    name: String,
    state: TypedSimpleState,
    hidden: usize,
    n_actions: usize,
    h: Tensor,
    c: Tensor,
}

impl std::fmt::Debug for OnnxPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxPolicy")
            .field("name", &self.name)
            .field("hidden", &self.hidden)
            .field("n_actions", &self.n_actions)
            .finish()
    }
}

fn zeros(hidden: usize) -> Result<Tensor, CopilotError> {
    Tensor::from_shape(&[1, 1, hidden], &vec![0f32; hidden]).map_err(model_err)
}

impl OnnxPolicy {
    /// Loads the policy at `path`; `name` labels it in tables.
    pub fn load(path: &Path, name: &str) -> Result<OnnxPolicy, CopilotError> {
        let bytes = std::fs::read(path)
            .map_err(|e| CopilotError::Model(format!("{}: {e}", path.display())))?;
        Self::from_bytes(&bytes, name)
            .map_err(|e| CopilotError::Model(format!("{}: {e}", path.display())))
    }

    /// Like [`OnnxPolicy::load`] from the bytes of an ONNX file.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<OnnxPolicy, CopilotError> {
        aibmi_proto::files::without_panic(|| Self::compile(bytes, name)).unwrap_or_else(|panic| {
            Err(model_err(format!(
                "a malformed model (tract failed on it: {panic})"
            )))
        })
    }

    fn compile(bytes: &[u8], name: &str) -> Result<OnnxPolicy, CopilotError> {
        let mut reader = bytes;
        let mut model = tract_onnx::onnx()
            .model_for_read(&mut reader)
            .map_err(model_err)?;
        let input_names: Vec<String> = model
            .inputs
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        let order: Vec<usize> = INPUTS
            .iter()
            .map(|want| {
                input_names.iter().position(|n| n == want).ok_or_else(|| {
                    CopilotError::Model(format!(
                        "no input `{want}` (the model has {input_names:?}; the contract is {INPUTS:?})"
                    ))
                })
            })
            .collect::<Result<_, _>>()?;
        if input_names.len() != INPUTS.len() {
            return Err(CopilotError::Model(format!(
                "inputs {input_names:?}, the contract has exactly {INPUTS:?}"
            )));
        }
        let h_shape = model
            .input_fact(order[1])
            .map_err(model_err)?
            .shape
            .as_concrete_finite()
            .map_err(model_err)?
            .ok_or_else(|| CopilotError::Model("h_in has no fixed shape [1, 1, H]".into()))?;
        let hidden = match h_shape.as_slice() {
            [1, 1, h] if *h > 0 => *h,
            other => {
                return Err(CopilotError::Model(format!(
                    "h_in has shape {other:?}, the contract is [1, 1, H]"
                )));
            }
        };
        // the runner feeds obs, h_in, c_in in this order whatever the file's order
        model
            .set_input_names(INPUTS)
            .map_err(|e| CopilotError::Model(format!("renaming inputs: {e}")))?;
        let outlet_names: Vec<String> = model
            .outputs
            .iter()
            .map(|o| {
                model
                    .outlet_label(*o)
                    .map_or_else(|| model.node(o.node).name.clone(), str::to_owned)
            })
            .collect();
        let outlets = OUTPUTS
            .iter()
            .map(|want| {
                outlet_names
                    .iter()
                    .position(|n| n == want)
                    .map(|i| model.outputs[i])
                    .ok_or_else(|| {
                        CopilotError::Model(format!(
                            "no output `{want}` (the model has {outlet_names:?}; the contract is {OUTPUTS:?})"
                        ))
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        model.select_output_outlets(&outlets).map_err(model_err)?;
        let model = model
            .with_input_fact(0, f32::fact([1, 4]).into())
            .map_err(model_err)?
            .with_input_fact(1, f32::fact([1, 1, hidden]).into())
            .map_err(model_err)?
            .with_input_fact(2, f32::fact([1, 1, hidden]).into())
            .map_err(model_err)?
            .into_optimized()
            .map_err(model_err)?;
        let out_shape = |i: usize| -> Result<Vec<usize>, CopilotError> {
            let fact = model.outlet_fact(model.outputs[i]).map_err(model_err)?;
            fact.shape.as_concrete().map(|s| s.to_vec()).ok_or_else(|| {
                CopilotError::Model(format!("output {} has no fixed shape", OUTPUTS[i]))
            })
        };
        let n_actions = match out_shape(0)?.as_slice() {
            [1, a] if *a > 0 => *a,
            other => {
                return Err(CopilotError::Model(format!(
                    "action has shape {other:?}, the contract is [1, A]"
                )));
            }
        };
        for i in [1, 2] {
            let s = out_shape(i)?;
            if s != [1, 1, hidden] {
                return Err(CopilotError::Model(format!(
                    "{} has shape {s:?}, expected [1, 1, {hidden}]",
                    OUTPUTS[i]
                )));
            }
        }
        let state = model
            .into_runnable()
            .map_err(model_err)?
            .spawn()
            .map_err(model_err)?;
        Ok(OnnxPolicy {
            name: name.to_owned(),
            state,
            hidden,
            n_actions,
            h: zeros(hidden)?,
            c: zeros(hidden)?,
        })
    }

    /// H, the LSTM's width.
    pub fn hidden(&self) -> usize {
        self.hidden
    }
}

impl Copilot for OnnxPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn n_actions(&self) -> usize {
        self.n_actions
    }

    fn reset(&mut self) {
        if let Ok(z) = zeros(self.hidden) {
            self.h = z.clone();
            self.c = z;
        }
    }

    fn act(&mut self, obs: Observation) -> Result<Vec<f64>, CopilotError> {
        let x = [
            obs.cursor[0] as f32,
            obs.cursor[1] as f32,
            obs.decoded[0] as f32,
            obs.decoded[1] as f32,
        ];
        if !x.iter().all(|v| v.is_finite()) {
            return Err(CopilotError::Output(format!(
                "non-finite observation {obs:?}"
            )));
        }
        let input = Tensor::from_shape(&[1, 4], &x).map_err(model_err)?;
        let out = self
            .state
            .run(tvec!(
                input.into(),
                self.h.clone().into(),
                self.c.clone().into()
            ))
            .map_err(model_err)?;
        let action: Vec<f64> = out[0]
            .to_plain_array_view::<f32>()
            .map_err(model_err)?
            .iter()
            .map(|v| f64::from(*v))
            .collect();
        if !action.iter().all(|v| v.is_finite()) {
            return Err(CopilotError::Output(format!(
                "{}: non-finite action {action:?}",
                self.name
            )));
        }
        self.h = out[1].clone().into_tensor();
        self.c = out[2].clone().into_tensor();
        // the contract says [-1, 1]: a model that strays is clamped, the charge field needs it
        Ok(action.iter().map(|a| a.clamp(-1.0, 1.0)).collect())
    }
}
