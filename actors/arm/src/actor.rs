//! The arm actor shell: one [`ArmCommand`] in, one tick of the driver, one [`ArmStatus`] out (and, for
//! the simulated Panda, the table's truth on `sim/world` first, for the rendered camera). The session
//! clock is the command's sample index, so the deadman and every motion run on the amplifier's time.
//! A real arm keeps a wall-clock deadman of its own inside its backend.

use std::path::PathBuf;
use std::sync::Arc;

use aibmi_proto::keys::{ARM_STATUS, SIM_WORLD};
use aibmi_proto::{AnyMessage, ArmAction, ArmCommand, ArmStatus, Clock, SimWorld, WorldObject};
use aibmi_runtime::{
    BuildError, Checkpoint, Flow, Node, NodeContext, NodeError, NodeFactory, Outbox, Received,
};

use crate::config::{ArmConfig, BackendKind};
use crate::driver::{ArmBackend, ArmDriver, ArmError, Gripper};
use crate::envelope::Limit;
use crate::layout::Layout;
use crate::saved::{Answer, SavedArm};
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
    /// The last command answered: one sent again gets the same answer.
    answer: Option<Answer>,
    /// Where the state is kept after every command (a lab share's arm).
    state_path: Option<PathBuf>,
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
            answer: None,
            state_path: config.state_path.clone(),
        })
    }

    /// The node going on from `saved`: the simulated arm and its table where they were, and the last
    /// answer (a real arm is where it stands).
    pub fn resumed(mut self, saved: &SavedArm) -> ArmNode {
        if let (Arm::Sim(d), Some(sim)) = (&mut self.arm, &saved.sim) {
            *d = sim.clone();
        }
        self.crosses = saved.crosses.clone();
        self.answer = saved.answer.clone();
        self
    }

    /// Factory for the runtime. A restarted arm goes on from its previous life's state (a supervisor's
    /// restart), or from its state file in the first life of a lab share that started again; otherwise
    /// a simulated arm starts at home on the paired layout, and a real one connects where it stands.
    pub fn factory(config: ArmConfig) -> NodeFactory {
        Arc::new(move |ctx: &NodeContext, checkpoint| {
            let node = ArmNode::new(&ctx.name, &config, &ctx.clock)?;
            let saved = match (checkpoint, &config.state_path) {
                (Some(cp), _) => cp.downcast::<SavedArm>().ok(),
                (None, Some(path)) if ctx.resumed_share => Some(Arc::new(
                    SavedArm::load(path).map_err(|e| BuildError(format!("{}: {e}", ctx.name)))?,
                )),
                _ => None,
            };
            Ok(Box::new(match saved {
                Some(saved) => {
                    let at = saved.answer.as_ref().map(|a| a.end_sample);
                    tracing::warn!(actor = %ctx.name, at, "the arm goes on where it stood");
                    node.resumed(&saved)
                }
                None => node,
            }) as Box<dyn Node>)
        })
    }

    fn world(&self, end_sample: u64) -> Option<SimWorld> {
        let Arm::Sim(d) = &self.arm else {
            return None;
        };
        Some(world(d.backend(), &self.crosses, end_sample))
    }

    fn saved(&self) -> SavedArm {
        SavedArm {
            sim: match &self.arm {
                Arm::Sim(d) => Some(d.clone()),
                Arm::Real(_) => None,
            },
            crosses: self.crosses.clone(),
            answer: self.answer.clone(),
        }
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
        if let Some(answer) = self
            .answer
            .as_ref()
            .filter(|a| c.end_sample <= a.end_sample)
        {
            // a command sent again when the loop resumed: the arm moved for it already
            if answer.end_sample == c.end_sample {
                tracing::info!(actor = %self.name, sample = c.end_sample, "a command sent again gets its first answer");
                if let Some(w) = &answer.world {
                    out.publish(&SIM_WORLD, c.end_sample, w);
                }
                out.publish(&ARM_STATUS, c.end_sample, &answer.status);
                return Ok(Flow::Wait);
            }
            return Err(NodeError::Rejected(format!(
                "a command for sample {} after the one for {}",
                c.end_sample, answer.end_sample
            )));
        }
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
        self.answer = Some(Answer {
            end_sample: c.end_sample,
            world: self.world(c.end_sample),
            status,
        });
        // kept before it is told: an answer lost with this process is given again from the file
        if let Some(path) = &self.state_path {
            self.saved().save(path).map_err(|e| {
                NodeError::Fatal(format!("{}: keeping the arm's state: {e}", self.name))
            })?;
        }
        let answer = self.answer.as_ref().expect("just answered");
        if let Some(w) = &answer.world {
            out.publish(&SIM_WORLD, c.end_sample, w);
        }
        out.publish(&ARM_STATUS, c.end_sample, &answer.status);
        Ok(Flow::Wait)
    }

    fn checkpoint(&self) -> Option<Checkpoint> {
        Some(Arc::new(self.saved()))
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

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::Table;
    use aibmi_proto::keys::ARM_COMMAND;
    use aibmi_runtime::deliver;

    fn command(end_sample: u64, vx: f64) -> ArmCommand {
        ArmCommand {
            end_sample,
            velocity: Table([vx, 0.0]),
            action: ArmAction::None,
            eligible: Vec::new(),
        }
    }

    /// The arm's status in what `node` published for `c`.
    fn status(node: &mut ArmNode, c: &ArmCommand) -> ArmStatus {
        let (_, out) = deliver(node, &ARM_COMMAND, c.end_sample, c).unwrap();
        let published = out.decoded().unwrap();
        assert_eq!(
            published.iter().map(|(t, _)| *t).collect::<Vec<_>>(),
            ["sim/world", "arm/status"]
        );
        match &published[1].1.body {
            AnyMessage::ArmStatus(s) => s.clone(),
            other => panic!("{other:?}"),
        }
    }

    fn node(config: &ArmConfig) -> ArmNode {
        ArmNode::new("arm", config, &Clock::default()).unwrap()
    }

    #[test]
    fn a_command_sent_again_gets_its_first_answer_and_the_arm_does_not_move_twice() {
        let mut arm = node(&ArmConfig::default());
        let first = status(&mut arm, &command(50, 0.04));
        let moved = first.position[0] - ArmConfig::default().sim.home[0];
        assert!(
            (moved - 0.04 * 0.05).abs() < 1e-9,
            "one tick at 4 cm/s: {moved}"
        );
        assert_eq!(status(&mut arm, &command(50, 0.04)), first, "sent again");
        let second = status(&mut arm, &command(100, 0.04));
        assert!((second.position[0] - first.position[0] - 0.002).abs() < 1e-9);
        let old = deliver(&mut arm, &ARM_COMMAND, 50, &command(50, 0.04));
        assert!(
            matches!(old, Err(NodeError::Rejected(ref why)) if why.contains("after the one for 100")),
            "{old:?}"
        );
    }

    #[test]
    fn a_resumed_share_s_arm_goes_on_from_its_state_file_where_it_stood() {
        let dir = tempfile::tempdir().unwrap();
        let config = ArmConfig {
            state_path: Some(dir.path().join("arm.json")),
            ..ArmConfig::default()
        };
        let mut arm = node(&config);
        let mut last = None;
        for k in 1..=10 {
            last = Some(status(&mut arm, &command(k * 50, 0.05)));
        }
        let last = last.unwrap();
        drop(arm);
        let ctx = |resumed_share| NodeContext {
            name: "arm".into(),
            session: "s".into(),
            clock: Clock::default(),
            epoch: 1,
            last_sample: None,
            resumed_share,
        };
        let factory = ArmNode::factory(config);
        // its process died after answering 500: the next life answers 500 as before, then moves on from there
        let mut back = factory(&ctx(true), None).unwrap();
        let (_, out) = deliver(back.as_mut(), &ARM_COMMAND, 500, &command(500, 0.05)).unwrap();
        let AnyMessage::ArmStatus(again) = &out.decoded().unwrap()[1].1.body else {
            panic!()
        };
        assert_eq!(again, &last);
        let (_, out) = deliver(back.as_mut(), &ARM_COMMAND, 550, &command(550, 0.05)).unwrap();
        let AnyMessage::ArmStatus(next) = &out.decoded().unwrap()[1].1.body else {
            panic!()
        };
        assert!(
            (next.position[0] - last.position[0] - 0.0025).abs() < 1e-9,
            "{next:?}"
        );
        // a share that starts the block does not read an old file: it starts at home
        let mut fresh = factory(&ctx(false), None).unwrap();
        let (_, out) = deliver(fresh.as_mut(), &ARM_COMMAND, 50, &command(50, 0.0)).unwrap();
        let AnyMessage::ArmStatus(home) = &out.decoded().unwrap()[1].1.body else {
            panic!()
        };
        assert_eq!(home.position[..2], ArmConfig::default().sim.home[..2]);
    }
}
