//! The arm actor shell: one [`ArmCommand`] in, one tick of the driver, one [`ArmStatus`] out (and, for
//! the simulated Panda, the table's truth on `sim/world` first, for the rendered camera). The session
//! clock is the command's sample index, so the deadman and every motion run on the amplifier's time.
//! A real arm keeps a wall-clock deadman of its own inside its backend.

use std::sync::Arc;

use aibmi_proto::keys::{ARM_STATUS, SIM_WORLD};
use aibmi_proto::{AnyMessage, ArmAction, ArmCommand, ArmStatus, Clock, SimWorld, WorldObject};
use aibmi_runtime::{
    BuildError, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};

use crate::config::{ArmConfig, BackendKind};
use crate::driver::{ArmBackend, ArmDriver, ArmError, Gripper};
use crate::envelope::Limit;
use crate::layout::Layout;
use crate::sim::SimPanda;

/// Class and colour indices (aibmi_proto's `CLASSES`, `COLOURS`) of the layout's cubes and crosses.
const CUBE_COLOURS: [u8; 4] = [0, 1, 2, 3];
const CROSS_COLOURS: [u8; 4] = [2, 4, 5, 1];

enum Arm {
    Sim(ArmDriver<SimPanda>),
    Real(ArmDriver<Box<dyn ArmBackend + Send>>),
}

/// The arm node.
pub struct ArmNode {
    name: String,
    arm: Arm,
    crosses: Vec<[f64; 2]>,
    rate: f64,
    tick_s: f64,
}

impl ArmNode {
    /// An arm node for `config` on `clock`: the simulated Panda over the paired task's table, or a real arm
    /// (connected now: a robot that does not answer fails here, clearly).
    pub fn new(name: &str, config: &ArmConfig, clock: &Clock) -> Result<ArmNode, BuildError> {
        let layout = Layout::paired();
        let arm = match config.backend {
            BackendKind::Sim => {
                let sim = SimPanda::new(config.sim.clone(), layout.cubes.clone());
                Arm::Sim(ArmDriver::new(config.envelope.clone(), sim))
            }
            BackendKind::Franka => Arm::Real(ArmDriver::new(
                config.envelope.clone(),
                crate::real::connect(config).map_err(|e| BuildError(e.to_string()))?,
            )),
        };
        Ok(ArmNode {
            name: name.to_owned(),
            arm,
            crosses: layout.crosses,
            rate: clock.raw_rate_hz,
            tick_s: clock.tick_s(),
        })
    }

    /// Factory for the runtime. A restarted simulated arm starts over at home on the paired layout
    /// (the referee's next reset puts its table back); a real one reconnects where it stands.
    pub fn factory(config: ArmConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, _| {
            Ok(Box::new(ArmNode::new(&ctx.name, &config, &ctx.clock)?) as Box<dyn Node>)
        })
    }

    fn world(&self, end_sample: u64) -> Option<SimWorld> {
        let Arm::Sim(d) = &self.arm else {
            return None;
        };
        Some(world(d.backend(), &self.crosses, end_sample))
    }
}

/// The simulated table's truth: `crosses` (in the layout's colour order) and the simulated arm's
/// cubes, gripper and end effector.
pub fn world(sim: &SimPanda, crosses: &[[f64; 2]], end_sample: u64) -> SimWorld {
    {
        let state = sim.state();
        let crosses = crosses
            .iter()
            .zip(CROSS_COLOURS)
            .map(|(&p, c)| WorldObject {
                class: 1,
                colour: c,
                position: p.into(),
                lift: 0.0,
            });
        let cubes = sim
            .blocks()
            .iter()
            .zip(CUBE_COLOURS)
            .enumerate()
            .map(|(i, (&p, c))| WorldObject {
                class: 0,
                colour: c,
                position: p.into(),
                lift: if sim.held() == Some(i) {
                    sim.lift()
                } else {
                    0.0
                },
            });
        SimWorld {
            end_sample,
            objects: crosses.chain(cubes).collect(),
            ee: state.position,
            gripper_closed: state.gripper == Gripper::Closed,
        }
    }
}

/// One command through a driver: the action, the velocity, one tick of `dt` s at `now_s`; the
/// arm's status after it. (The node's whole job, also used by in-process loops.)
pub fn apply<B: ArmBackend>(
    d: &mut ArmDriver<B>,
    c: &ArmCommand,
    now_s: f64,
    dt: f64,
) -> Result<ArmStatus, ArmError> {
    let mut refused = None;
    let mut limits = 0u8;
    let action = match &c.action {
        ArmAction::None => Ok(()),
        ArmAction::Pick(at) => d.pick(**at),
        ArmAction::Place(at) => d.place(**at),
        ArmAction::Reset { home, cubes, .. } => {
            let cubes: Vec<[f64; 2]> = cubes.iter().map(|&c| c.into()).collect();
            d.reset(*home, &cubes)
        }
    };
    if let Err(e) = action {
        refused = Some(e.to_string());
    }
    if d.command(now_s, *c.velocity).is_err() {
        limits |= bit(Limit::NotFinite);
    }
    if c.eligible.iter().flatten().all(|v| v.is_finite()) {
        d.set_eligible(c.eligible.iter().map(|&e| e.into()).collect());
    }
    let limited = d.tick(now_s, dt)?;
    for l in &limited.limits {
        limits |= bit(*l);
    }
    let state = d.backend().state();
    Ok(ArmStatus {
        end_sample: c.end_sample,
        position: state.position,
        velocity: limited.velocity.into(),
        gripper_closed: state.gripper == Gripper::Closed,
        holding: state.holding,
        busy: d.busy(),
        limits,
        refused,
    })
}

fn bit(l: Limit) -> u8 {
    match l {
        Limit::NotFinite => 1,
        Limit::Deadman => 2,
        Limit::Speed => 4,
        Limit::Workspace => 8,
    }
}

impl Node for ArmNode {
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        let c = match &input.message.body {
            AnyMessage::ArmCommand(c) => c,
            AnyMessage::EndOfStream(_) => return Ok(Flow::Done),
            other => return Err(NodeError::Rejected(format!("unexpected message {other:?}"))),
        };
        if let ArmAction::Reset { crosses, .. } = &c.action {
            self.crosses = crosses.iter().map(|&c| c.into()).collect();
        }
        let now_s = c.end_sample as f64 / self.rate;
        let status = match &mut self.arm {
            Arm::Sim(d) => apply(d, c, now_s, self.tick_s),
            Arm::Real(d) => apply(d, c, now_s, self.tick_s),
        }
        .map_err(|e| NodeError::Fatal(format!("{}: {e}", self.name)))?;
        if let Some(r) = &status.refused {
            tracing::warn!(actor = %self.name, sample = c.end_sample, "arm command refused: {r}");
        }
        if let Some(w) = self.world(c.end_sample) {
            out.publish(&SIM_WORLD, c.end_sample, &w);
        }
        out.publish(&ARM_STATUS, c.end_sample, &status);
        Ok(Flow::Wait)
    }
}

impl ArmBackend for Box<dyn ArmBackend + Send> {
    fn state(&self) -> crate::driver::ArmState {
        (**self).state()
    }
    fn step(
        &mut self,
        velocity: crate::Vec2,
        z: f64,
        dt: f64,
    ) -> Result<(), crate::driver::ArmError> {
        (**self).step(velocity, z, dt)
    }
    fn grasp(&mut self) -> Result<(), crate::driver::ArmError> {
        (**self).grasp()
    }
    fn release(&mut self) -> Result<(), crate::driver::ArmError> {
        (**self).release()
    }
    fn reset(
        &mut self,
        home: [f64; 3],
        blocks: &[crate::Vec2],
    ) -> Result<bool, crate::driver::ArmError> {
        (**self).reset(home, blocks)
    }
}
