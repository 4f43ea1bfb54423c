//! The CLDA trainer actor shell: pairs each decoder output with the task state of the same tick, updates
//! the sufficient statistics and the running gain while adapting, and at each sync (an adapting block's
//! trial end) sends the decoder new parameters and saves the decoder state.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use aibmi_proto::keys::CLDA_PARAMS;
use aibmi_proto::{AnyMessage, DecoderOutput, TaskState};
use aibmi_runtime::{
    BuildError, Checkpoint, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::clda::Clda;
use crate::config::CldaConfig;
use crate::decoder_dir::DecoderDir;
use crate::intention::{prompted, toward_target};
use crate::params_msg::to_message;
use crate::state::Action;

/// CLDA trainer settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainerConfig {
    /// The decoder directory the session starts from (the same as the decoder's).
    pub decoder_dir: PathBuf,
    /// Where the adapted decoder is saved at every sync and at the end (a decoder directory).
    pub save_dir: Option<PathBuf>,
    /// Adaptation constants.
    pub clda: CldaConfig,
}

impl Default for TrainerConfig {
    fn default() -> Self {
        TrainerConfig {
            decoder_dir: PathBuf::from("decoder"),
            save_dir: None,
            clda: CldaConfig::default(),
        }
    }
}

#[derive(Clone)]
struct TrainerCheckpoint {
    clda: Arc<Clda>,
    version: u64,
    last: u64,
}

/// The CLDA trainer node.
pub struct TrainerNode {
    name: String,
    config: TrainerConfig,
    dir: DecoderDir,
    clda: Arc<Clda>,
    version: u64,
    outputs: BTreeMap<u64, DecoderOutput>,
    states: BTreeMap<u64, TaskState>,
    /// Newest tick handled.
    last: u64,
}

impl TrainerNode {
    /// Loads the starting decoder state.
    pub fn open(name: &str, config: &TrainerConfig) -> Result<TrainerNode, BuildError> {
        let dir = DecoderDir::load(&config.decoder_dir).map_err(|e| e.to_string())?;
        let clda = Clda::new(dir.params.clone(), &dir.manifest.kf, &config.clda);
        Ok(TrainerNode {
            name: name.to_string(),
            config: config.clone(),
            version: dir.manifest.syncs,
            clda: Arc::new(clda),
            dir,
            outputs: BTreeMap::new(),
            states: BTreeMap::new(),
            last: 0,
        })
    }

    /// Factory for the runtime: a restart continues from the statistics of the previous life.
    pub fn factory(config: TrainerConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, cp: Option<Checkpoint>| {
            let mut node = TrainerNode::open(&ctx.name, &config)?;
            if let Some(cp) = cp.and_then(|c| c.downcast_ref::<TrainerCheckpoint>().cloned()) {
                node.clda = cp.clda;
                node.version = cp.version;
                node.last = cp.last;
                tracing::warn!(actor = %ctx.name, version = cp.version, "CLDA trainer restarted from its checkpoint");
            }
            Ok(Box::new(node) as Box<dyn Node>)
        })
    }

    fn save(&mut self) -> Result<(), NodeError> {
        let Some(dir) = self.config.save_dir.clone() else {
            return Ok(());
        };
        let mut saved = self.dir.clone();
        saved.params = self.clda.params().clone();
        saved.manifest.syncs = self.version;
        saved
            .save_to(&dir)
            .map_err(|e| NodeError::Fatal(format!("saving the decoder state: {e}")))?;
        saved.path = dir;
        self.dir = saved;
        Ok(())
    }

    fn handle(&mut self, tick: u64, out: &mut Outbox) -> Result<(), NodeError> {
        if !(self.outputs.contains_key(&tick) && self.states.contains_key(&tick)) {
            return Ok(()); // the other half of this tick has not arrived yet
        }
        let o = self.outputs.remove(&tick).expect("checked above");
        let s = self.states.remove(&tick).expect("checked above");
        self.last = tick;
        // anything older can no longer be paired
        self.outputs.retain(|k, _| *k > tick);
        self.states.retain(|k, _| *k > tick);
        if s.sync {
            self.version += 1;
            tracing::debug!(actor = %self.name, version = self.version, tick, "sync: new parameters for the decoder");
            out.publish(
                &CLDA_PARAMS,
                tick,
                &to_message(self.clda.params(), self.version),
            );
            self.save()?;
        } else if s.adapt {
            let samples = match s.prompted {
                Some(a) => prompted(Action::from_output_index(a as usize).unwrap_or(Action::Left)),
                None => match s.target {
                    Some(t) => toward_target(*o.cursor, *t, &self.config.clda),
                    None => return Ok(()),
                },
            };
            let y = DVector::from_iterator(o.hidden.len(), o.hidden.iter().map(|v| f64::from(*v)));
            if y.len() != self.clda.params().n_obs() {
                return Err(NodeError::Rejected(format!(
                    "decoder output has {} hidden values, the statistics {}",
                    y.len(),
                    self.clda.params().n_obs()
                )));
            }
            Arc::make_mut(&mut self.clda).observe(&samples, &y);
        }
        Ok(())
    }
}

impl Node for TrainerNode {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::DecoderOutput(o) => {
                tracing::trace!(actor = %self.name, end_sample = o.end_sample, "decoder output");
                if o.end_sample > self.last {
                    self.outputs.insert(o.end_sample, o.clone());
                    self.handle(o.end_sample, out)?;
                }
                Ok(Flow::Wait)
            }
            AnyMessage::TaskState(s) => {
                tracing::trace!(actor = %self.name, end_sample = s.end_sample, "task state");
                if s.end_sample > self.last {
                    self.states.insert(s.end_sample, s.clone());
                    self.handle(s.end_sample, out)?;
                }
                Ok(Flow::Wait)
            }
            AnyMessage::EndOfStream(_) => Ok(Flow::Done),
            other => Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        }
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(TrainerCheckpoint {
            clda: self.clda.clone(),
            version: self.version,
            last: self.last,
        }))
    }

    fn finish(&mut self, _out: &mut Outbox) -> Result<(), NodeError> {
        self.save()?;
        tracing::info!(actor = %self.name, syncs = self.version, updates = self.clda.updates(), "CLDA trainer finished");
        Ok(())
    }
}
