//! The real Panda through the Franka Control Interface (libfranka-rs, feature `franka`).
//!
//! [`FrankaArm`] is an [`ArmBackend`]: the driver's enveloped commands go into a shared cell, and a
//! background thread runs libfranka's 1 kHz Cartesian velocity loop on them. Each cycle it reads the
//! latest (vx, vy, z), makes vz a P-control toward z clamped to the same speed limit, replaces a command
//! older than `stale_after_ms` with a ramp to a standstill (a deadman of its own, independent of the
//! driver's), and limits the change of the sent velocity to `max_accel`; libfranka's low-pass filter
//! (`cutoff_hz`) and its rate limiter (velocity, acceleration and jerk limits of the Panda) act after
//! that. Grasps and releases run on that thread too (stop, lower, gripper, rise), reported as busy until
//! done; a second thread owns the gripper's connection and runs its blocking commands.
//!
//! Frames: x and y are the robot base frame's (m), as everywhere in this crate; z is relative to the
//! table (the z law's frame), `table_z_in_base` above the base frame's origin.
//!
//! Nothing here pretends: without a robot at the configured address [`FrankaArm::connect`] fails, and
//! once libfranka's loop has ended (a reflex, the user stop, a lost connection) every command fails
//! with its message.

pub mod control;

use std::net::ToSocketAddrs;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, SyncSender};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::driver::{ArmBackend, ArmError, ArmState, Gripper};
use control::{GripperDone, GripperOp, Motion, Params, Sequencer, Tick};

/// The Franka Control Interface's command port (libfranka: `robot::service_types::COMMAND_PORT`).
const ROBOT_PORT: u16 = 1337;
/// The Franka Hand's command port (libfranka: `gripper::types::COMMAND_PORT`).
const GRIPPER_PORT: u16 = 1338;
/// After a drop, the loop ends once the velocity libfranka commands is below this (m/s)...
const FINISH_SPEED: f64 = 1e-4;
/// ...or after this long at the latest (s).
const FINISH_TIMEOUT_S: f64 = 2.0;

/// How to reach and drive the Panda. Every field has a default (`#[serde(default)]`); unknown fields are
/// refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrankaConfig {
    /// IP address or host name of the robot's control unit (the FCI), which also serves the gripper.
    /// Default `172.16.0.2`, Franka's usual FCI address.
    pub address: String,
    /// Fail if the control thread cannot get real-time priority (libfranka's `RealtimeConfig::Enforce`;
    /// needs a PREEMPT_RT kernel or `CAP_SYS_NICE`). Default true; false only for tests on a desk.
    pub enforce_realtime: bool,
    /// How long [`FrankaArm::connect`] waits for the robot and the gripper to answer (ms). Default 5000.
    pub connect_timeout_ms: u64,
    /// Height of the table frame's origin in the robot base frame (m): base z = table z + this. Default
    /// 0.06: with the Panda bolted to the table top (the base frame's origin on the table) the grasp
    /// height −0.045 puts the end effector (`O_T_EE`, the fingertips' centre with the Franka Hand)
    /// 1.5 cm above the table. Measure it on the rig before the first run.
    pub table_z_in_base: f64,
    /// Scale on the commanded 2-D velocity (1: as the driver commands it). Default 1.
    pub xy_gain: f64,
    /// Proportional gain of the height control: vz = gain × (z target − z) (1/s). Default 4: 1 cm off
    /// gives 4 cm/s.
    pub z_gain: f64,
    /// Speed cap of the horizontal velocity's norm and of the vertical velocity (m/s), whatever the
    /// driver sent (it already holds SPEC 9's 5 cm/s). Default 0.05.
    pub max_speed: f64,
    /// Largest change of the sent velocity (m/s²): ramps instead of steps. Default 0.5 (libfranka's
    /// translational limit is 13 m/s²; at 1 kHz this also keeps the jerk under 1000 × max_accel).
    pub max_accel: f64,
    /// Cutoff of libfranka's first-order low-pass filter on the sent velocity (Hz; 1000 disables it).
    /// Default 100, libfranka's default.
    pub cutoff_hz: f64,
    /// The backend's own deadman: a command older than this ramps the arm to a standstill, grasp motions
    /// included, until a fresh one comes (ms). Default 100.
    pub stale_after_ms: u64,
    /// Height a grasp or release lowers to (m, table frame). Default −0.045, the simulation's.
    pub grasp_z: f64,
    /// A height counts as reached within this (m). Default 0.001.
    pub z_tolerance: f64,
    /// Width the gripper closes to in a grasp (m): the blocks' width. Default 0.025.
    pub grasp_width: f64,
    /// Tolerance of the grasp width, both ways (m): outside it the grasp counts as missed. Default 0.008.
    pub grasp_epsilon: f64,
    /// Finger speed of grasps and releases (m/s). Default 0.05.
    pub grasp_speed: f64,
    /// Grasping force (N). Default 20.
    pub grasp_force: f64,
    /// Width the gripper opens to in a release, or after a missed grasp (m). Default 0.08 (the Franka
    /// Hand's full opening).
    pub open_width: f64,
    /// Home the gripper (calibrate its width: the fingers close and open) when connecting. Default false.
    pub gripper_homing: bool,
}

impl Default for FrankaConfig {
    fn default() -> Self {
        FrankaConfig {
            address: "172.16.0.2".into(),
            enforce_realtime: true,
            connect_timeout_ms: 5000,
            table_z_in_base: 0.06,
            xy_gain: 1.0,
            z_gain: 4.0,
            max_speed: 0.05,
            max_accel: 0.5,
            cutoff_hz: 100.0,
            stale_after_ms: 100,
            grasp_z: -0.045,
            z_tolerance: 0.001,
            grasp_width: 0.025,
            grasp_epsilon: 0.008,
            grasp_speed: 0.05,
            grasp_force: 20.0,
            open_width: 0.08,
            gripper_homing: false,
        }
    }
}

impl FrankaConfig {
    /// Checks that every value is finite and in a range the Panda and its hand accept.
    pub fn validate(&self) -> Result<(), ArmError> {
        // (name, value, lower bound, lower bound allowed, upper bound)
        let checks = [
            ("table_z_in_base", self.table_z_in_base, -1.0, false, 1.0),
            ("xy_gain", self.xy_gain, 0.0, false, 2.0),
            ("z_gain", self.z_gain, 0.0, false, 50.0),
            ("max_speed", self.max_speed, 0.0, false, 0.1),
            // one cycle's change of acceleration is at most max_accel: 5 m/s² keeps 5000 m/s³ < 6500
            ("max_accel", self.max_accel, 0.0, false, 5.0),
            ("cutoff_hz", self.cutoff_hz, 0.0, false, 1000.0),
            ("grasp_z", self.grasp_z, -0.5, false, 0.5),
            ("z_tolerance", self.z_tolerance, 0.0, false, 0.01),
            ("grasp_width", self.grasp_width, 0.0, true, 0.08),
            ("grasp_epsilon", self.grasp_epsilon, 0.0, true, 0.08),
            ("grasp_speed", self.grasp_speed, 0.0, false, 0.1),
            ("grasp_force", self.grasp_force, 0.0, false, 70.0),
            ("open_width", self.open_width, 0.0, false, 0.08),
        ];
        for (name, v, lo, lo_ok, hi) in checks {
            let above = v > lo || (lo_ok && v == lo);
            if !(v.is_finite() && above && v <= hi) {
                let open = if lo_ok { '[' } else { '(' };
                return Err(ArmError::Backend(format!(
                    "franka config: {name} = {v} is outside {open}{lo}, {hi}]"
                )));
            }
        }
        if self.address.trim().is_empty() {
            return Err(ArmError::Backend("franka config: empty address".into()));
        }
        if !(1..=1000).contains(&self.stale_after_ms) {
            return Err(ArmError::Backend(format!(
                "franka config: stale_after_ms = {} is outside 1..=1000",
                self.stale_after_ms
            )));
        }
        if self.connect_timeout_ms == 0 {
            return Err(ArmError::Backend(
                "franka config: connect_timeout_ms is 0".into(),
            ));
        }
        Ok(())
    }

    fn params(&self) -> Params {
        Params {
            xy_gain: self.xy_gain,
            z_gain: self.z_gain,
            max_speed: self.max_speed,
            max_accel: self.max_accel,
            grasp_z: self.grasp_z,
            z_tolerance: self.z_tolerance,
            stale_after_s: self.stale_after_ms as f64 * 1e-3,
        }
    }
}

/// What the driver's thread and the control threads share.
#[derive(Debug)]
struct Cell {
    /// The latest command: 2-D velocity (m/s) and height (m, table frame), and when it came.
    command: [f64; 3],
    stamp: Option<Instant>,
    /// A grasp motion asked for and not yet taken by the loop.
    start: Option<Motion>,
    /// A gripper command's end, not yet taken by the loop.
    gripper_done: Option<GripperDone>,
    /// Measured position (m; base x, y, table z).
    position: [f64; 3],
    gripper: Gripper,
    busy: bool,
    /// libfranka's loop has ended with this: every command fails.
    fatal: Option<String>,
    /// A gripper command failed: reported once, by the next command.
    gripper_error: Option<String>,
    /// The arm is being dropped: stop and end the loop.
    shutdown: bool,
}

type Shared = Arc<Mutex<Cell>>;

fn lock(shared: &Shared) -> MutexGuard<'_, Cell> {
    // a panic on another thread is reported through `fatal`; the data stays usable
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

/// What the threads tell `connect`.
enum Ready {
    Robot(Result<[f64; 3], String>),
    Gripper(Result<Gripper, String>),
    Running(Result<(), String>),
}

/// A connected Panda with its Franka Hand, running its control loop until dropped.
pub struct FrankaArm {
    cfg: FrankaConfig,
    shared: Shared,
    control: Option<JoinHandle<()>>,
    gripper: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for FrankaArm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrankaArm")
            .field("address", &self.cfg.address)
            .field("state", &self.state())
            .finish()
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

impl FrankaArm {
    /// Connects to the robot and its gripper at `cfg.address` and starts the control loop, the arm
    /// holding still until the first command. Fails, naming the address, if the configuration is invalid,
    /// the address does not resolve, the robot or the gripper does not answer within
    /// `connect_timeout_ms`, or libfranka refuses (version, real-time priority, robot not ready).
    pub fn connect(cfg: FrankaConfig) -> Result<FrankaArm, ArmError> {
        cfg.validate()?;
        let addr = cfg.address.clone();
        let fail = |what: String| ArmError::Backend(format!("Franka at {addr}: {what}"));
        // libfranka unwraps the resolution: do it first so that a bad address is an error, not a panic
        for port in [ROBOT_PORT, GRIPPER_PORT] {
            let resolved = (addr.as_str(), port)
                .to_socket_addrs()
                .map_err(|e| fail(format!("cannot resolve the address: {e}")))?;
            if resolved.count() == 0 {
                return Err(fail("the address resolves to nothing".into()));
            }
        }
        let shared: Shared = Arc::new(Mutex::new(Cell {
            command: [0.0; 3],
            stamp: None,
            start: None,
            gripper_done: None,
            position: [f64::NAN; 3],
            gripper: Gripper::Open,
            busy: false,
            fatal: None,
            gripper_error: None,
            shutdown: false,
        }));
        let (ready_tx, ready_rx) = mpsc::sync_channel(4);
        let (go_tx, go_rx) = mpsc::sync_channel(1);
        let (op_tx, op_rx) = mpsc::channel();
        let gripper = spawn("franka-gripper", {
            let (cfg, shared, ready) = (cfg.clone(), shared.clone(), ready_tx.clone());
            move || gripper_thread(&cfg, &shared, &ready, op_rx)
        })?;
        let control = spawn("franka-control", {
            let (cfg, shared) = (cfg.clone(), shared.clone());
            move || control_thread(&cfg, &shared, &ready_tx, go_rx, op_tx)
        })?;
        let timeout_ms = cfg.connect_timeout_ms;
        let deadline = Instant::now() + Duration::from_millis(timeout_ms);
        let wait = || ready_rx.recv_timeout(deadline.saturating_duration_since(Instant::now()));
        let (mut robot, mut hand) = (None, None);
        while robot.is_none() || hand.is_none() {
            match wait() {
                Ok(Ready::Robot(r)) => robot = Some(r),
                Ok(Ready::Gripper(g)) => hand = Some(g),
                Ok(Ready::Running(r)) => {
                    robot = Some(Err(r.err().unwrap_or_else(|| "started too early".into())))
                }
                Err(_) => break,
            }
        }
        let started = match (robot, hand) {
            (Some(Ok(position)), Some(Ok(g))) => {
                let mut c = lock(&shared);
                c.position = position;
                c.gripper = g;
                drop(c);
                go_tx
                    .send(())
                    .map_err(|_| "the control thread ended".to_string())
                    .and_then(|()| match wait() {
                        Ok(Ready::Running(Ok(()))) => Ok(()),
                        Ok(Ready::Running(Err(e))) => Err(e),
                        Ok(_) => Err("unexpected start-up message".into()),
                        Err(RecvTimeoutError::Timeout) => Err(format!(
                            "the control loop did not start within {timeout_ms} ms"
                        )),
                        Err(RecvTimeoutError::Disconnected) => {
                            Err("the control thread ended".into())
                        }
                    })
            }
            (robot, hand) => {
                let missing = |what: &str, port: u16| {
                    format!("no answer from the {what} within {timeout_ms} ms (tcp port {port})")
                };
                let robot =
                    robot.map_or_else(|| Err(missing("robot", ROBOT_PORT)), |r| r.map(drop));
                let hand =
                    hand.map_or_else(|| Err(missing("gripper", GRIPPER_PORT)), |g| g.map(drop));
                Err([robot.err(), hand.err()]
                    .into_iter()
                    .flatten()
                    .collect::<Vec<_>>()
                    .join("; "))
            }
        };
        match started {
            Ok(()) => Ok(FrankaArm {
                cfg,
                shared,
                control: Some(control),
                gripper: Some(gripper),
            }),
            Err(e) => {
                // the threads end by themselves (no go, a closed channel, a failed loop): detached, so
                // that a hung connection never hangs the caller
                lock(&shared).shutdown = true;
                drop((go_tx, control, gripper));
                Err(fail(e))
            }
        }
    }

    /// The configuration it runs with.
    pub fn config(&self) -> &FrankaConfig {
        &self.cfg
    }

    fn begin(&mut self, motion: Motion) -> Result<(), ArmError> {
        let what = match motion {
            Motion::Pick => "pick",
            Motion::Place => "place",
        };
        let mut c = lock(&self.shared);
        check(&mut c)?;
        if c.busy || c.start.is_some() {
            return Err(ArmError::Busy(what));
        }
        c.start = Some(motion);
        Ok(())
    }
}

/// The loop's end is fatal; a gripper failure is reported once.
fn check(c: &mut Cell) -> Result<(), ArmError> {
    if let Some(e) = &c.fatal {
        return Err(ArmError::Backend(e.clone()));
    }
    match c.gripper_error.take() {
        Some(e) => Err(ArmError::Backend(e)),
        None => Ok(()),
    }
}

fn spawn(name: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, ArmError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|e| ArmError::Backend(format!("cannot start the {name} thread: {e}")))
}

impl ArmBackend for FrankaArm {
    /// The last measured end-effector position (`O_T_EE`'s translation; z in the table frame), the
    /// gripper, and whether a grasp motion is running or asked for.
    fn state(&self) -> ArmState {
        let c = lock(&self.shared);
        ArmState {
            position: c.position,
            gripper: c.gripper,
            busy: c.busy || c.start.is_some(),
            // a missed grasp opens the gripper again: closed means it holds a block
            holding: c.gripper == Gripper::Closed,
        }
    }

    /// Hands the command to the control loop and returns; `dt` is not needed (the loop runs on the
    /// robot's clock). The command stays valid for `stale_after_ms`. A non-finite one is refused and
    /// does not refresh it.
    fn step(&mut self, velocity: Vec2, z: f64, _dt: f64) -> Result<(), ArmError> {
        let mut c = lock(&self.shared);
        check(&mut c)?;
        if !(velocity[0].is_finite() && velocity[1].is_finite() && z.is_finite()) {
            return Err(ArmError::Backend(format!(
                "a non-finite command: velocity {velocity:?}, z {z}"
            )));
        }
        c.command = [velocity[0], velocity[1], z];
        c.stamp = Some(Instant::now());
        Ok(())
    }

    fn grasp(&mut self) -> Result<(), ArmError> {
        self.begin(Motion::Pick)
    }

    fn release(&mut self) -> Result<(), ArmError> {
        self.begin(Motion::Place)
    }
}

impl Drop for FrankaArm {
    /// Ramps the arm to a standstill, ends libfranka's loop and closes both connections.
    fn drop(&mut self) {
        lock(&self.shared).shutdown = true;
        for t in [self.control.take(), self.gripper.take()]
            .into_iter()
            .flatten()
        {
            let _ = t.join();
        }
    }
}

/// How far the control thread got (where its failure is reported).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// Connecting: `connect` waits for `Ready::Robot`.
    Connecting,
    /// Connected, waiting for go or starting the loop: `connect` waits for `Ready::Running`.
    Starting,
    /// The loop runs: failures go to `Cell::fatal`.
    Running,
}

fn control_thread(
    cfg: &FrankaConfig,
    shared: &Shared,
    ready: &SyncSender<Ready>,
    go: Receiver<()>,
    gripper: Sender<GripperOp>,
) {
    let mut stage = Stage::Connecting;
    let result = catch_unwind(AssertUnwindSafe(|| {
        run_robot(cfg, shared, ready, go, gripper, &mut stage)
    }));
    let error = match result {
        Ok(Ok(())) => return,
        Ok(Err(e)) => e,
        Err(p) => format!("the control thread panicked: {}", panic_message(p)),
    };
    let mut c = lock(shared);
    c.fatal
        .get_or_insert_with(|| format!("Franka at {}: {error}", cfg.address));
    c.busy = false;
    drop(c);
    let _ = ready.try_send(match stage {
        Stage::Connecting => Ready::Robot(Err(error)),
        Stage::Starting | Stage::Running => Ready::Running(Err(error)),
    });
}

fn run_robot(
    cfg: &FrankaConfig,
    shared: &Shared,
    ready: &SyncSender<Ready>,
    go: Receiver<()>,
    gripper: Sender<GripperOp>,
    stage: &mut Stage,
) -> Result<(), String> {
    let rt = if cfg.enforce_realtime {
        ::franka::RealtimeConfig::Enforce
    } else {
        ::franka::RealtimeConfig::Ignore
    };
    let mut robot = ::franka::Robot::new(&cfg.address, rt, None).map_err(|e| {
        format!(
            "cannot connect to the robot (Franka Control Interface, tcp port {ROBOT_PORT}): {e}"
        )
    })?;
    robot
        .set_default_behavior()
        .map_err(|e| format!("setting the default collision behaviour: {e}"))?;
    let s = robot
        .read_once()
        .map_err(|e| format!("reading the robot state: {e}"))?;
    *stage = Stage::Starting;
    let _ = ready.send(Ready::Robot(Ok(measured(cfg, &s))));
    if go.recv().is_err() {
        // connect gave up (the gripper failed, or a timeout): never move
        return Ok(());
    }
    let params = cfg.params();
    let mut seq = Sequencer::new();
    let mut winding_down = 0.0;
    // the loop never waits for the lock: when the driver's thread holds it, the cycle runs on the command
    // seen last (its age still grows) and its writes wait for the next cycle
    let (mut last_command, mut stamp, mut shutdown) = ([0.0; 3], None::<Instant>, false);
    let (mut new_gripper, mut new_error, mut local_done) = (None, None, None);
    let callback = |state: &::franka::RobotState,
                    period: &Duration|
     -> ::franka::CartesianVelocities {
        use ::franka::MotionFinished;
        if *stage != Stage::Running {
            *stage = Stage::Running;
            let _ = ready.try_send(Ready::Running(Ok(())));
        }
        let dt = period.as_secs_f64();
        let position = measured(cfg, state);
        let mut cell = match shared.try_lock() {
            Ok(c) => Some(c),
            Err(TryLockError::Poisoned(p)) => Some(p.into_inner()),
            Err(TryLockError::WouldBlock) => None,
        };
        let (start, done) = match cell.as_deref_mut() {
            Some(c) => {
                c.position = position;
                (last_command, stamp, shutdown) = (c.command, c.stamp, c.shutdown);
                (c.start.take(), c.gripper_done.take())
            }
            None => (None, None),
        };
        let age_s = match stamp {
            Some(t) if !shutdown => t.elapsed().as_secs_f64(),
            _ => f64::INFINITY,
        };
        let out = seq.tick(
            &params,
            Tick {
                position,
                command: last_command,
                age_s,
                dt,
                start,
                gripper: done.or_else(|| local_done.take()),
            },
        );
        if let Some(op) = out.request
            && gripper.send(op).is_err()
        {
            local_done = Some(GripperDone::Failed("the gripper's thread has ended".into()));
        }
        new_gripper = out.gripper.or(new_gripper);
        new_error = out.error.or(new_error.take());
        if let Some(c) = cell.as_deref_mut() {
            if let Some(g) = new_gripper.take() {
                c.gripper = g;
            }
            if let Some(e) = new_error.take() {
                c.gripper_error = Some(format!("Franka at {}: gripper: {e}", cfg.address));
            }
            // with the start taken above, under the same lock: never a cycle where neither says busy
            c.busy = seq.busy();
        }
        drop(cell);
        let v = out.velocity;
        let command = ::franka::CartesianVelocities::new([v[0], v[1], v[2], 0.0, 0.0, 0.0], None);
        if shutdown {
            winding_down += dt;
            let sent = &state.O_dP_EE_c;
            let speed = (sent[0] * sent[0] + sent[1] * sent[1] + sent[2] * sent[2]).sqrt();
            if (seq.at_rest() && speed < FINISH_SPEED) || winding_down > FINISH_TIMEOUT_S {
                return command.motion_finished();
            }
        }
        command
    };
    // libfranka's rate limiter (`limit_rate`: the Panda's velocity, acceleration and jerk limits) and
    // its low-pass filter act on what the callback returns
    robot
        .control_cartesian_velocities(
            callback,
            ::franka::ControllerMode::JointImpedance,
            true,
            cfg.cutoff_hz,
        )
        .map_err(|e| format!("the control loop ended: {e}"))
}

/// `O_T_EE`'s translation (column-major 4×4: elements 12, 13, 14), z in the table frame.
fn measured(cfg: &FrankaConfig, s: &::franka::RobotState) -> [f64; 3] {
    [
        s.O_T_EE[12],
        s.O_T_EE[13],
        s.O_T_EE[14] - cfg.table_z_in_base,
    ]
}

fn gripper_thread(
    cfg: &FrankaConfig,
    shared: &Shared,
    ready: &SyncSender<Ready>,
    ops: Receiver<GripperOp>,
) {
    let result = catch_unwind(AssertUnwindSafe(|| {
        let connected = (|| {
            let mut g = ::franka::Gripper::new(&cfg.address).map_err(|e| {
                format!("cannot connect to the gripper (tcp port {GRIPPER_PORT}): {e}")
            })?;
            if cfg.gripper_homing {
                g.homing().map_err(|e| format!("homing the gripper: {e}"))?;
            }
            let s = g
                .read_once()
                .map_err(|e| format!("reading the gripper state: {e}"))?;
            let state = if s.is_grasped {
                Gripper::Closed
            } else {
                Gripper::Open
            };
            Ok((g, state))
        })();
        let mut g = match connected {
            Ok((g, state)) => {
                let _ = ready.send(Ready::Gripper(Ok(state)));
                g
            }
            Err(e) => {
                let _ = ready.send(Ready::Gripper(Err(e)));
                return;
            }
        };
        // ends when the control thread drops its sender
        for op in ops {
            let done = match op {
                GripperOp::Grasp => match g.grasp(
                    cfg.grasp_width,
                    cfg.grasp_speed,
                    cfg.grasp_force,
                    Some(cfg.grasp_epsilon),
                    Some(cfg.grasp_epsilon),
                ) {
                    Ok(true) => GripperDone::Grasped,
                    Ok(false) => GripperDone::Missed,
                    Err(e) => GripperDone::Failed(format!("grasp: {e}")),
                },
                GripperOp::Open => match g.move_gripper(cfg.open_width, cfg.grasp_speed) {
                    Ok(true) => GripperDone::Opened,
                    Ok(false) => GripperDone::Failed("the gripper did not open".into()),
                    Err(e) => GripperDone::Failed(format!("open: {e}")),
                },
            };
            lock(shared).gripper_done = Some(done);
        }
    }));
    if let Err(p) = result {
        let msg = format!("the gripper thread panicked: {}", panic_message(p));
        lock(shared).gripper_error = Some(format!("Franka at {}: {msg}", cfg.address));
        let _ = ready.try_send(Ready::Gripper(Err(msg)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_valid_and_an_empty_table_gives_them() {
        let d = FrankaConfig::default();
        d.validate().unwrap();
        let parsed: FrankaConfig = toml::from_str("").unwrap();
        assert_eq!(parsed, d);
        assert_eq!(d.stale_after_ms, 100);
        let p = d.params();
        assert!((p.stale_after_s - 0.1).abs() < 1e-12);
        let c: FrankaConfig = toml::from_str("address = \"panda.lab\"\nz_gain = 2.0").unwrap();
        assert_eq!((c.address.as_str(), c.z_gain), ("panda.lab", 2.0));
        assert!(toml::from_str::<FrankaConfig>("adress = \"x\"").is_err());
    }

    #[test]
    fn out_of_range_values_are_refused() {
        let bad = [
            FrankaConfig {
                max_speed: 0.5,
                ..Default::default()
            },
            FrankaConfig {
                max_accel: 20.0,
                ..Default::default()
            },
            FrankaConfig {
                z_gain: f64::NAN,
                ..Default::default()
            },
            FrankaConfig {
                stale_after_ms: 0,
                ..Default::default()
            },
            FrankaConfig {
                address: " ".into(),
                ..Default::default()
            },
            FrankaConfig {
                grasp_force: 0.0,
                ..Default::default()
            },
        ];
        for c in bad {
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains("franka config"), "{e}");
        }
        let e = FrankaArm::connect(FrankaConfig {
            cutoff_hz: 0.0,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains("cutoff_hz"), "{e}");
    }

    #[test]
    fn the_arm_can_move_to_the_actor_thread() {
        fn send<T: Send>() {}
        send::<FrankaArm>();
    }

    #[test]
    fn without_a_robot_connect_fails_and_names_the_address() {
        // loopback only: nothing listens on the FCI's ports here
        let e = FrankaArm::connect(FrankaConfig {
            address: "127.0.0.1".into(),
            connect_timeout_ms: 3000,
            ..Default::default()
        })
        .unwrap_err();
        let ArmError::Backend(msg) = &e else {
            panic!("{e:?}")
        };
        assert!(msg.contains("Franka at 127.0.0.1"), "{msg}");
        assert!(msg.contains("robot") && msg.contains("gripper"), "{msg}");
    }
}
