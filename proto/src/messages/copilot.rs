//! What the cursor copilot publishes each tick.

use crate::{InvalidMessage, Kind, Message, Screen};
use serde::{Deserialize, Serialize};

/// One copilot tick (SPEC 8): the decoded velocity it saw, the charges it put on the candidate goals,
/// the field's velocity and the blend the referee applies. With no copilot the blend is the decoded
/// velocity and there are no charges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CopilotOutput {
    /// Raw sample index of the decoder output it answers (the tick's clock).
    pub end_sample: u64,
    /// The cursor it assumed: the decoder's.
    pub cursor: Screen,
    /// The decoder's velocity.
    pub decoded: Screen,
    /// The charge field's velocity v_CP.
    pub field_velocity: Screen,
    /// The velocity that moves the cursor this tick.
    pub velocity: Screen,
    /// The candidate goals, in action order.
    pub goals: Vec<Screen>,
    /// The charge on each goal.
    pub charges: Vec<f64>,
    /// The LSTM (or posterior) was reset at this tick: a trial started.
    pub reset: bool,
    /// Copilot inference plus charge field (ns).
    pub latency_ns: u64,
}

impl Message for CopilotOutput {
    const KIND: Kind = Kind::CopilotOutput;
    fn validate(&self) -> Result<(), InvalidMessage> {
        let vectors = [
            self.cursor,
            self.decoded,
            self.field_velocity,
            self.velocity,
        ]
        .map(<[f64; 2]>::from);
        if vectors
            .iter()
            .flatten()
            .chain(self.goals.iter().flatten())
            .chain(&self.charges)
            .any(|v| !v.is_finite())
        {
            return Err("non-finite copilot output".into());
        }
        if self.charges.len() != self.goals.len() {
            return Err(InvalidMessage(format!(
                "{} charges for {} goals",
                self.charges.len(),
                self.goals.len()
            )));
        }
        Ok(())
    }
}
