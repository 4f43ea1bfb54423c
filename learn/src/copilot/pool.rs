//! The environments PPO steps together: which user each slot has (the surrogate or one of the simulated
//! EEG participants), a new block when a slot's block ends, and one tick of every environment, on
//! several threads when participants make the ticks expensive.
//!
//! Every environment is deterministic on its own, so the threads change nothing but the time.

use std::sync::Arc;

use super::eeg_user::LoadedParticipant;
use super::env::{CursorEnv, EnvConfig, EnvError, EnvStep};

/// The user of a slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// SPEC 8's surrogate.
    Surrogate,
    /// The participant of this index.
    Participant(usize),
}

/// Block numbers of the participants' training blocks start here (a session's own blocks are below
/// 100, so a training block never replays one a session ran).
pub const TRAINING_BLOCKS: u32 = 1000;

/// Environments stepped together.
pub struct EnvPool {
    cfg: EnvConfig,
    participants: Vec<Arc<LoadedParticipant>>,
    slots: Vec<Slot>,
    envs: Vec<CursorEnv>,
    next_seed: u64,
    next_block: u32,
    threads: usize,
}

impl std::fmt::Debug for EnvPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvPool")
            .field("slots", &self.slots)
            .field("next_seed", &self.next_seed)
            .finish()
    }
}

/// The slots of `envs` environments of which a `fraction` (rounded, none without participants) run the
/// participants, in turn, participant `i` taking `shares[i]` turns in a row; the others the surrogate.
pub fn mixed_slots(envs: usize, shares: &[u32], fraction: f64) -> Vec<Slot> {
    let turns: Vec<usize> = shares
        .iter()
        .enumerate()
        .flat_map(|(i, &s)| std::iter::repeat_n(i, s as usize))
        .collect();
    let n = if turns.is_empty() {
        0
    } else {
        ((envs as f64 * fraction.clamp(0.0, 1.0)).round() as usize).min(envs)
    };
    (0..envs)
        .map(|e| {
            if e < n {
                Slot::Participant(turns[e % turns.len()])
            } else {
                Slot::Surrogate
            }
        })
        .collect()
}

impl EnvPool {
    /// One environment per slot; task seeds follow `seed` (one more for every block made, in slot
    /// order), participant blocks follow `first_block`.
    pub fn new(
        cfg: EnvConfig,
        participants: Vec<Arc<LoadedParticipant>>,
        slots: Vec<Slot>,
        seed: u64,
        first_block: u32,
        threads: usize,
    ) -> Result<EnvPool, EnvError> {
        let mut pool = EnvPool::empty(cfg, participants, slots, seed, first_block, threads);
        for e in 0..pool.slots.len() {
            let env = pool.make(e)?;
            pool.envs.push(env);
        }
        Ok(pool)
    }

    /// The evaluation pool of [`super::ppo::evaluate`]: `envs` environments per slot kind in `slots`,
    /// environment `e` seeded `seed + 7919 e`, participant blocks from `first_block`.
    pub fn fixed(
        cfg: EnvConfig,
        participants: Vec<Arc<LoadedParticipant>>,
        slots: Vec<Slot>,
        seed: u64,
        first_block: u32,
        threads: usize,
    ) -> Result<EnvPool, EnvError> {
        let mut pool = EnvPool::empty(cfg, participants, slots, seed, first_block, threads);
        for (e, slot) in pool.slots.iter().enumerate() {
            let s = seed.wrapping_add(e as u64 * 7919);
            pool.envs.push(match *slot {
                Slot::Surrogate => CursorEnv::new(pool.cfg.clone(), s),
                Slot::Participant(p) => CursorEnv::with_participant(
                    pool.cfg.clone(),
                    s,
                    &pool.participants[p],
                    first_block + e as u32,
                )?,
            });
        }
        Ok(pool)
    }

    fn empty(
        cfg: EnvConfig,
        participants: Vec<Arc<LoadedParticipant>>,
        slots: Vec<Slot>,
        seed: u64,
        first_block: u32,
        threads: usize,
    ) -> EnvPool {
        EnvPool {
            cfg,
            participants,
            envs: Vec::with_capacity(slots.len()),
            slots,
            next_seed: seed,
            next_block: first_block,
            threads: threads.max(1),
        }
    }

    fn make(&mut self, e: usize) -> Result<CursorEnv, EnvError> {
        self.next_seed = self.next_seed.wrapping_add(1);
        Ok(match self.slots[e] {
            Slot::Surrogate => CursorEnv::new(self.cfg.clone(), self.next_seed),
            Slot::Participant(p) => {
                let block = self.next_block;
                self.next_block += 1;
                CursorEnv::with_participant(
                    self.cfg.clone(),
                    self.next_seed,
                    &self.participants[p],
                    block,
                )?
            }
        })
    }

    /// The environments, in slot order.
    pub fn envs(&self) -> &[CursorEnv] {
        &self.envs
    }

    /// The slots.
    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// Replaces slot `e`'s environment by a new block.
    pub fn renew(&mut self, e: usize) -> Result<(), EnvError> {
        self.envs[e] = self.make(e)?;
        Ok(())
    }

    /// One tick of every environment `active` marks, with its `actions`; `None` for the others.
    pub fn step(
        &mut self,
        actions: &[Vec<f64>],
        active: &[bool],
    ) -> Vec<Option<Result<EnvStep, EnvError>>> {
        let run = |envs: &mut [CursorEnv], actions: &[Vec<f64>], active: &[bool]| {
            envs.iter_mut()
                .zip(actions)
                .zip(active)
                .map(|((env, a), on)| on.then(|| env.step(Some(a.clone()))))
                .collect::<Vec<_>>()
        };
        let heavy = self.slots.iter().any(|s| *s != Slot::Surrogate);
        if !heavy || self.threads == 1 {
            return run(&mut self.envs, actions, active);
        }
        let per = self.envs.len().div_ceil(self.threads).max(1);
        std::thread::scope(|scope| {
            let handles: Vec<_> = self
                .envs
                .chunks_mut(per)
                .zip(actions.chunks(per))
                .zip(active.chunks(per))
                .map(|((envs, a), on)| scope.spawn(move || run(envs, a, on)))
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("an environment thread panicked"))
                .collect()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::copilot::eeg_user::EegParticipant;

    #[test]
    fn a_fraction_of_the_slots_runs_the_participants_in_turn() {
        let slots = mixed_slots(8, &[1, 1], 0.5);
        assert_eq!(
            slots,
            [
                Slot::Participant(0),
                Slot::Participant(1),
                Slot::Participant(0),
                Slot::Participant(1),
                Slot::Surrogate,
                Slot::Surrogate,
                Slot::Surrogate,
                Slot::Surrogate,
            ]
        );
        assert!(
            mixed_slots(8, &[], 0.5)
                .iter()
                .all(|s| *s == Slot::Surrogate)
        );
        assert!(
            mixed_slots(8, &[0], 0.5)
                .iter()
                .all(|s| *s == Slot::Surrogate)
        );
        assert_eq!(mixed_slots(4, &[1], 2.0), vec![Slot::Participant(0); 4]);
    }

    #[test]
    fn a_participant_with_a_larger_share_runs_more_slots() {
        let slots = mixed_slots(8, &[1, 2], 0.75);
        let count = |i| slots.iter().filter(|s| **s == Slot::Participant(i)).count();
        assert_eq!((count(0), count(1)), (2, 4));
        assert_eq!(
            slots[..3],
            [
                Slot::Participant(0),
                Slot::Participant(1),
                Slot::Participant(1)
            ]
        );
        assert_eq!(slots[6..], [Slot::Surrogate, Slot::Surrogate]);
    }

    /// The fixture decoder (trained for the healthy participant of seed 3).
    fn fixture() -> Arc<LoadedParticipant> {
        LoadedParticipant::load(&EegParticipant {
            profile: "healthy".into(),
            seed: 3,
            decoder: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../tests/fixtures/decoder"),
            share: 1,
        })
        .unwrap()
    }

    /// Steps `ticks` ticks of a pool of two participants and a surrogate, all charging goal 0; returns
    /// every step's reward and the observations after.
    fn run(threads: usize, ticks: usize) -> (Vec<f64>, Vec<[f64; 2]>) {
        let mut cfg = EnvConfig::default();
        cfg.task.radial_trials = 2;
        let slots = vec![Slot::Participant(0), Slot::Surrogate, Slot::Participant(0)];
        let mut pool =
            EnvPool::new(cfg, vec![fixture()], slots, 7, TRAINING_BLOCKS, threads).unwrap();
        let mut actions = vec![vec![-1.0; 9]; 3];
        for a in &mut actions {
            a[0] = 1.0;
        }
        let mut rewards = Vec::new();
        for _ in 0..ticks {
            for (e, r) in pool.step(&actions, &[true; 3]).into_iter().enumerate() {
                rewards.push(r.unwrap().unwrap().reward);
                if pool.envs()[e].finished() {
                    pool.renew(e).unwrap();
                }
            }
        }
        let decoded = pool
            .envs()
            .iter()
            .map(|e| e.observation().decoded)
            .collect();
        (rewards, decoded)
    }

    #[test]
    fn threads_change_nothing_and_each_participant_block_has_its_own_noise() {
        let (one, decoded) = run(1, 120);
        assert_eq!(run(2, 120), (one, decoded.clone()));
        // the two participant slots run different blocks of the same participant
        assert_ne!(decoded[0], decoded[2]);
        assert!(decoded[0][0].hypot(decoded[0][1]) > 0.0);
    }
}
