//! `aibmi eval copilot`: center-out 8 with each copilot, SPEC 7's figures side by side. With the surrogate
//! user (SPEC 8) the block runs in-process through the referee's center-out rules; every copilot goes
//! through the same charge field and blend as in a session. With several `--seed`s every participant
//! (or surrogate user) runs every copilot, and the figures are given per seed and over all of them.

use std::path::PathBuf;

use aibmi_copilot::bayes::{BayesConfig, Prior};
use aibmi_copilot::{Copilot, CopilotChoice};
use aibmi_learn::copilot::env::{CursorEnv, EnvConfig};
use aibmi_referee::{BlockMetrics, TrialRecord};
use anyhow::{Context, Result, bail};
use serde::Serialize;

use aibmi_study::session::EvaluatedBlock;

/// Where the project's trained PPO policy lives in the repository.
pub const SHIPPED_PPO: &str = "models/copilot/ppo.onnx";

/// One `--copilot` value.
#[derive(Debug, Clone, PartialEq)]
pub enum CopilotArg {
    /// No copilot.
    None,
    /// The project's shipped PPO policy.
    Ppo,
    /// Bayesian goal inference.
    Bayes,
    /// Bayesian goal inference told the task's order (center-out-and-back: out from the centre, then
    /// back to it).
    BayesTask,
    /// Any ONNX policy that meets the contract.
    File(PathBuf),
    /// A copilot as the actor's configuration gives it: a TOML file holding the `copilot` table's
    /// content (`kind = "bayes"`, `sigma = 0.3`, ...).
    Config(PathBuf),
    /// The upper bound (surrogate user only): all the charge on the true target.
    Oracle,
}

impl std::str::FromStr for CopilotArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "none" => CopilotArg::None,
            "ppo" => CopilotArg::Ppo,
            "bayes" => CopilotArg::Bayes,
            "bayes-task" => CopilotArg::BayesTask,
            "oracle" => CopilotArg::Oracle,
            f if f.ends_with(".onnx") => CopilotArg::File(PathBuf::from(f)),
            f if f.ends_with(".toml") => CopilotArg::Config(PathBuf::from(f)),
            other => {
                return Err(format!(
                    "`{other}`: expected none, ppo, bayes, bayes-task, oracle, a FILE.onnx or a COPILOT.toml"
                ));
            }
        })
    }
}

impl CopilotArg {
    /// The label in tables and JSON.
    pub fn label(&self) -> String {
        match self {
            CopilotArg::None => "none".into(),
            CopilotArg::Ppo => "ppo".into(),
            CopilotArg::Bayes => "bayes".into(),
            CopilotArg::BayesTask => "bayes-task".into(),
            CopilotArg::Oracle => "oracle".into(),
            CopilotArg::File(p) | CopilotArg::Config(p) => p.display().to_string(),
        }
    }

    /// The copilot configuration an actor would get.
    pub fn choice(&self) -> Result<CopilotChoice> {
        Ok(match self {
            CopilotArg::None => CopilotChoice::None,
            CopilotArg::Bayes => CopilotChoice::Bayes(BayesConfig::default()),
            CopilotArg::BayesTask => CopilotChoice::Bayes(BayesConfig {
                prior: Prior::center_out_and_back(),
                ..BayesConfig::default()
            }),
            CopilotArg::Ppo => CopilotChoice::Onnx {
                path: super::repo_file(SHIPPED_PPO).with_context(|| {
                    format!("the shipped PPO policy ({SHIPPED_PPO}) is missing: `aibmi train copilot` writes one")
                })?,
            },
            CopilotArg::File(p) => CopilotChoice::Onnx { path: p.clone() },
            CopilotArg::Config(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading the copilot {}", p.display()))?;
                toml::from_str(&text)
                    .with_context(|| format!("the copilot {}", p.display()))?
            }
            CopilotArg::Oracle => bail!("the oracle copilot knows the goal: only with --user surrogate"),
        })
    }

    /// The copilot itself, for `radius`'s candidates (built as the actor builds it).
    fn build(&self, radius: f64) -> Result<Option<Box<dyn Copilot>>> {
        actor_config(self, radius, &AssistSettings::default())?
            .copilot()
            .map_err(anyhow::Error::msg)
    }
}

/// Who closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EvalUser {
    /// SPEC 8's surrogate user, in-process.
    Surrogate,
    /// The simulated EEG participant through DSP, decoder and copilot actors.
    SimEeg,
}

/// The command's options.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalCopilotOptions {
    /// none, ppo (the shipped policy), bayes, bayes-task (told the task's order), FILE.onnx, or
    /// COPILOT.toml (the copilot actor's `copilot` table, e.g. `kind = "bayes"`); give it several times
    /// to compare.
    #[arg(long = "copilot", required = true)]
    pub copilots: Vec<CopilotArg>,
    /// Who closes the loop.
    #[arg(long, value_enum, default_value = "surrogate")]
    pub user: EvalUser,
    /// Participant profile (sim-eeg).
    #[arg(long, default_value = "healthy")]
    pub profile: String,
    /// Target diameter (a.u.; 0.2 = 2.3 cm).
    #[arg(long, default_value_t = 0.2)]
    pub target_diameter: f64,
    /// Radial trials per copilot.
    #[arg(long, default_value_t = 64)]
    pub trials: usize,
    /// Hold that acquires a target (s; SPEC 6: 0.5; the copilot's training environment: 2).
    #[arg(long, default_value_t = 0.5)]
    pub hold_s: f64,
    /// Trial timeout (s; SPEC 6 and the training environment: 24; the authors': 10).
    #[arg(long, default_value_t = 24.0)]
    pub timeout_s: f64,
    /// Radius of the radial targets (a.u.; SPEC 6 and the training environment: 0.7; the authors': 0.8).
    #[arg(long, default_value_t = 0.7)]
    pub radius: f64,
    /// Seed: the participant (sim-eeg) or the surrogate user's noise, and the targets' order; give it
    /// several times for the figures of each and over all of them.
    #[arg(long = "seed", default_value = "1")]
    pub seeds: Vec<u64>,
    /// The charge field and blend every copilot runs with (TOML with `[charge]` and `[blend]` tables, as
    /// in the copilot actor's configuration); default SPEC 8's (softmax temperature 0.2, alpha blend).
    #[arg(long)]
    pub assist: Option<PathBuf>,
    /// Print one JSON object whose `results` list has one metrics.json block per copilot.
    #[arg(long)]
    pub json: bool,
    /// sim-eeg: where the participant's decoder and the recordings go (and where a decoder from an
    /// earlier run is reused), `DIR/sSEED` for each seed when there are several; default
    /// `aibmi-eval-PROFILE-sSEED` in the system's temporary directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The charge field and the blend (the copilot actor's `charge` and `blend`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AssistSettings {
    /// The charge field.
    pub charge: aibmi_copilot::charge::ChargeConfig,
    /// The blend.
    pub blend: aibmi_copilot::Blend,
}

#[derive(Debug, Serialize)]
struct Report {
    user: String,
    profile: Option<String>,
    target_diameter: f64,
    seeds: Vec<u64>,
    assist: AssistSettings,
    /// One block per copilot; with several seeds, all the seeds' blocks of that copilot taken as one
    /// ([`BlockMetrics::from_blocks`]).
    results: Vec<BlockMetrics>,
    /// With several seeds, each seed's blocks.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    per_seed: Vec<SeedResults>,
}

/// One seed's blocks, one per copilot.
#[derive(Debug, Serialize)]
struct SeedResults {
    seed: u64,
    results: Vec<BlockMetrics>,
}

/// The center-out block of `opts` (SPEC 6's unless overridden).
fn task_config(opts: &EvalCopilotOptions) -> aibmi_referee::CenterOutConfig {
    aibmi_referee::CenterOutConfig {
        radial_trials: opts.trials,
        diameter: opts.target_diameter,
        hold_s: opts.hold_s,
        timeout_s: opts.timeout_s,
        radius: opts.radius,
        ..aibmi_referee::CenterOutConfig::default()
    }
}

/// One center-out block with the surrogate user of `seed` and `copilot`: its figures and trials.
pub fn surrogate_block(
    copilot: &CopilotArg,
    opts: &EvalCopilotOptions,
    assist: &AssistSettings,
    seed: u64,
) -> Result<EvaluatedBlock> {
    let cfg = EnvConfig {
        task: task_config(opts),
        charge: assist.charge.clone(),
        blend: assist.blend.clone(),
        ..EnvConfig::default()
    };
    let mut env = CursorEnv::new(cfg.clone(), seed);
    let mut policy = if *copilot == CopilotArg::Oracle {
        None
    } else {
        copilot.build(cfg.task.radius)?
    };
    if let Some(p) = policy.as_mut() {
        if p.n_actions() != env.goals().len() {
            bail!(
                "{}: {} actions, center-out has {} candidate goals",
                copilot.label(),
                p.n_actions(),
                env.goals().len()
            );
        }
        p.reset();
    }
    while !env.finished() {
        let actions = match policy.as_mut() {
            Some(p) => Some(p.act(env.observation()).map_err(anyhow::Error::msg)?),
            None if *copilot == CopilotArg::Oracle => {
                let goal = env
                    .target()
                    .and_then(|t| aibmi_copilot::candidates::nearest(env.goals(), t));
                Some(
                    (0..env.goals().len())
                        .map(|i| if Some(i) == goal { 1.0 } else { -1.0 })
                        .collect(),
                )
            }
            None => None,
        };
        let step = env.step(actions).map_err(anyhow::Error::msg)?;
        if step.trial_end
            && let Some(p) = policy.as_mut()
        {
            p.reset();
        }
    }
    let mut m = BlockMetrics::from_records("center_out", env.records(), cfg.clock.raw_rate_hz);
    m.copilot = copilot.label();
    Ok((m, env.records().to_vec()))
}

/// The copilot actor's configuration for `arg` on center-out at `radius`.
fn actor_config(
    arg: &CopilotArg,
    radius: f64,
    assist: &AssistSettings,
) -> Result<aibmi_copilot::CopilotConfig> {
    Ok(aibmi_copilot::CopilotConfig {
        copilot: arg.choice()?,
        radius,
        charge: assist.charge.clone(),
        blend: assist.blend.clone(),
        ..aibmi_copilot::CopilotConfig::default()
    })
}

/// Runs the command.
pub async fn run(opts: &EvalCopilotOptions) -> Result<()> {
    if opts.copilots.is_empty() {
        bail!("give at least one --copilot");
    }
    if !(opts.target_diameter > 0.0 && opts.target_diameter < 1.4) {
        bail!(
            "--target-diameter {} a.u. is out of range (0, 1.4)",
            opts.target_diameter
        );
    }
    let mut seeds = opts.seeds.clone();
    seeds.sort_unstable();
    seeds.dedup();
    if seeds.len() != opts.seeds.len() {
        bail!("a --seed is given twice: {:?}", opts.seeds);
    }
    let assist: AssistSettings = super::read_toml(opts.assist.as_deref())?;
    // the copilot actors' configurations, read once for every participant (and before any runs)
    let actor_configs = match opts.user {
        EvalUser::Surrogate => Vec::new(),
        EvalUser::SimEeg => opts
            .copilots
            .iter()
            .map(|c| Ok((c.label(), actor_config(c, opts.radius, &assist)?)))
            .collect::<Result<Vec<_>>>()?,
    };
    let mut per_seed = Vec::new();
    for &seed in &opts.seeds {
        let blocks = match opts.user {
            EvalUser::Surrogate => opts
                .copilots
                .iter()
                .map(|c| surrogate_block(c, opts, &assist, seed))
                .collect::<Result<Vec<_>>>()?,
            EvalUser::SimEeg => sim_eeg_blocks(opts, &actor_configs, seed).await?,
        };
        per_seed.push((seed, blocks));
    }
    let results = if let [(_, blocks)] = per_seed.as_slice() {
        blocks.iter().map(|(m, _)| m.clone()).collect()
    } else {
        pooled(&per_seed)
    };
    let report = Report {
        user: match opts.user {
            EvalUser::Surrogate => "surrogate".into(),
            EvalUser::SimEeg => "sim-eeg".into(),
        },
        profile: (opts.user == EvalUser::SimEeg).then(|| opts.profile.clone()),
        target_diameter: opts.target_diameter,
        seeds: opts.seeds.clone(),
        assist,
        results,
        per_seed: if per_seed.len() > 1 {
            per_seed
                .into_iter()
                .map(|(seed, blocks)| SeedResults {
                    seed,
                    results: blocks.into_iter().map(|(m, _)| m).collect(),
                })
                .collect()
        } else {
            Vec::new()
        },
    };
    if opts.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

/// One center-out block per copilot (`copilots`: label and actor configuration) with the simulated EEG
/// participant of `seed`.
async fn sim_eeg_blocks(
    opts: &EvalCopilotOptions,
    copilots: &[(String, aibmi_copilot::CopilotConfig)],
    seed: u64,
) -> Result<Vec<EvaluatedBlock>> {
    let out = match &opts.out {
        Some(dir) if opts.seeds.len() > 1 => dir.join(format!("s{seed}")),
        Some(dir) => dir.clone(),
        None => {
            // a profile file's path made one file name
            let profile: String = opts
                .profile
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            std::env::temp_dir().join(format!("aibmi-eval-{profile}-s{seed}"))
        }
    };
    if !opts.json {
        println!(
            "participant {} seed {seed}: decoder and recordings in {}",
            opts.profile,
            out.display()
        );
    }
    Ok(aibmi_study::session::copilot_blocks(
        &opts.profile,
        seed,
        &out,
        copilots,
        &task_config(opts),
    )
    .await?)
}

/// Each copilot's blocks over all the seeds taken as one.
fn pooled(per_seed: &[(u64, Vec<EvaluatedBlock>)]) -> Vec<BlockMetrics> {
    let copilots = per_seed.first().map_or(0, |(_, b)| b.len());
    (0..copilots)
        .map(|i| {
            let blocks: Vec<&[TrialRecord]> =
                per_seed.iter().map(|(_, b)| b[i].1.as_slice()).collect();
            let mut m = BlockMetrics::from_blocks(
                "center_out",
                &blocks,
                aibmi_proto::Clock::default().raw_rate_hz,
            );
            m.copilot = per_seed[0].1[i].0.copilot.clone();
            m
        })
        .collect()
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn print_table(r: &Report) {
    let seeds: Vec<String> = r.seeds.iter().map(u64::to_string).collect();
    println!(
        "center-out 8, {} user{}, {:.2} a.u. targets ({:.1} cm), seed{} {}:",
        r.user,
        r.profile
            .as_ref()
            .map_or(String::new(), |p| format!(" ({p})")),
        r.target_diameter,
        r.target_diameter * aibmi_referee::config::CM_PER_AU,
        if seeds.len() > 1 { "s" } else { "" },
        seeds.join(", ")
    );
    println!(
        "  field: softmax temperature {}; blend {:?}",
        r.assist
            .charge
            .softmax_temperature
            .map_or("none".into(), |t| t.to_string()),
        r.assist.blend
    );
    for s in &r.per_seed {
        println!("  seed {}:", s.seed);
        print_blocks(&s.results);
    }
    if !r.per_seed.is_empty() {
        println!("  all {} seeds as one block per copilot:", r.per_seed.len());
    }
    print_blocks(&r.results);
    if !r.per_seed.is_empty() {
        for (i, m) in r.results.iter().enumerate().skip(1) {
            let ratios: Vec<String> = r
                .per_seed
                .iter()
                .map(|s| opt(ratio(&s.results, i), 2))
                .collect();
            println!("  {}: x first per seed {}", m.copilot, ratios.join(" / "));
        }
    }
    println!("  (x first: hit rate relative to the first copilot listed)");
}

/// Copilot `i`'s hit rate relative to the first copilot's.
fn ratio(blocks: &[BlockMetrics], i: usize) -> Option<f64> {
    let base = blocks.first()?.hit_rate_per_min;
    (base > 0.0).then(|| blocks[i].hit_rate_per_min / base)
}

fn print_blocks(blocks: &[BlockMetrics]) {
    println!(
        "  {:<28} {:>7} {:>9} {:>10} {:>8} {:>10} {:>10} {:>9} {:>8}",
        "copilot",
        "trials",
        "success",
        "hits/min",
        "x first",
        "median t",
        "dial-in",
        "path eff",
        "ITR"
    );
    for (i, m) in blocks.iter().enumerate() {
        println!(
            "  {:<28} {:>7} {:>8.1}% {:>10.2} {:>8} {:>9}s {:>9}s {:>8}% {:>8}",
            m.copilot,
            m.trials,
            m.success_pct,
            m.hit_rate_per_min,
            opt(ratio(blocks, i), 2),
            opt(m.median_trial_time_s, 2),
            opt(m.median_dial_in_s, 2),
            opt(m.path_efficiency_pct, 1),
            opt(m.fitts_itr_bps, 2)
        );
    }
}
