//! `aibmi eval copilot`: center-out 8 with each copilot, SPEC 7's figures side by side. With the surrogate
//! user (SPEC 8) the block runs in-process through the referee's center-out rules; every copilot goes
//! through the same charge field and blend as in a session.

use std::path::PathBuf;

use aibmi_copilot::bayes::BayesConfig;
use aibmi_copilot::{Copilot, CopilotChoice};
use aibmi_learn::copilot::env::{CursorEnv, EnvConfig};
use aibmi_referee::BlockMetrics;
use anyhow::{Context, Result, bail};
use serde::Serialize;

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
    /// Any ONNX policy that meets the contract.
    File(PathBuf),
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
            "oracle" => CopilotArg::Oracle,
            f if f.ends_with(".onnx") => CopilotArg::File(PathBuf::from(f)),
            other => {
                return Err(format!(
                    "`{other}`: expected none, ppo, bayes, oracle or a FILE.onnx"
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
            CopilotArg::Oracle => "oracle".into(),
            CopilotArg::File(p) => p.display().to_string(),
        }
    }

    /// The copilot configuration an actor would get.
    pub fn choice(&self) -> Result<CopilotChoice> {
        Ok(match self {
            CopilotArg::None => CopilotChoice::None,
            CopilotArg::Bayes => CopilotChoice::Bayes(BayesConfig::default()),
            CopilotArg::Ppo => CopilotChoice::Onnx {
                path: super::repo_file(SHIPPED_PPO).with_context(|| {
                    format!("the shipped PPO policy ({SHIPPED_PPO}) is missing: `aibmi train copilot` writes one")
                })?,
            },
            CopilotArg::File(p) => CopilotChoice::Onnx { path: p.clone() },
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
    /// none, ppo (the shipped policy), bayes, or FILE.onnx; give it several times to compare.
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
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The charge field and blend every copilot runs with (TOML with `[charge]` and `[blend]` tables, as
    /// in the copilot actor's configuration); default SPEC 8's (softmax temperature 0.2, alpha blend).
    #[arg(long)]
    pub assist: Option<PathBuf>,
    /// Print one JSON object whose `results` list has one metrics.json block per copilot.
    #[arg(long)]
    pub json: bool,
    /// sim-eeg: where the participant's decoder and the recordings go (and where a decoder from an
    /// earlier run is reused); default `aibmi-eval-PROFILE-sSEED` in the system's temporary directory.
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
    seed: u64,
    assist: AssistSettings,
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

/// One center-out block with the surrogate user and `copilot`.
pub fn surrogate_block(
    copilot: &CopilotArg,
    opts: &EvalCopilotOptions,
    assist: &AssistSettings,
) -> Result<BlockMetrics> {
    let cfg = EnvConfig {
        task: task_config(opts),
        charge: assist.charge.clone(),
        blend: assist.blend.clone(),
        ..EnvConfig::default()
    };
    let seed = opts.seed;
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
    let mut m = BlockMetrics::from_records("center_out", env.records(), 1000.0);
    m.copilot = copilot.label();
    Ok(m)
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
    let assist: AssistSettings = super::read_toml(opts.assist.as_deref())?;
    let results = match opts.user {
        EvalUser::Surrogate => opts
            .copilots
            .iter()
            .map(|c| surrogate_block(c, opts, &assist))
            .collect::<Result<Vec<_>>>()?,
        EvalUser::SimEeg => {
            let copilots = opts
                .copilots
                .iter()
                .map(|c| Ok((c.label(), actor_config(c, opts.radius, &assist)?)))
                .collect::<Result<Vec<_>>>()?;
            let out = opts.out.clone().unwrap_or_else(|| {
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
                std::env::temp_dir().join(format!("aibmi-eval-{profile}-s{}", opts.seed))
            });
            if !opts.json {
                println!(
                    "participant {} seed {}: decoder and recordings in {}",
                    opts.profile,
                    opts.seed,
                    out.display()
                );
            }
            super::session::copilot_blocks(
                &opts.profile,
                opts.seed,
                &out,
                &copilots,
                &task_config(opts),
            )
            .await?
        }
    };
    let report = Report {
        user: match opts.user {
            EvalUser::Surrogate => "surrogate".into(),
            EvalUser::SimEeg => "sim-eeg".into(),
        },
        profile: (opts.user == EvalUser::SimEeg).then(|| opts.profile.clone()),
        target_diameter: opts.target_diameter,
        seed: opts.seed,
        assist,
        results,
    };
    if opts.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

fn print_table(r: &Report) {
    println!(
        "center-out 8, {} user{}, {:.2} a.u. targets ({:.1} cm), seed {}:",
        r.user,
        r.profile
            .as_ref()
            .map_or(String::new(), |p| format!(" ({p})")),
        r.target_diameter,
        r.target_diameter * aibmi_referee::config::CM_PER_AU,
        r.seed
    );
    println!(
        "  field: softmax temperature {}; blend {:?}",
        r.assist
            .charge
            .softmax_temperature
            .map_or("none".into(), |t| t.to_string()),
        r.assist.blend
    );
    let base = r.results.first().map(|m| m.hit_rate_per_min);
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
    for m in &r.results {
        let ratio = base.filter(|b| *b > 0.0).map(|b| m.hit_rate_per_min / b);
        println!(
            "  {:<28} {:>7} {:>8.1}% {:>10.2} {:>8} {:>9}s {:>9}s {:>8}% {:>8}",
            m.copilot,
            m.trials,
            m.success_pct,
            m.hit_rate_per_min,
            opt(ratio, 2),
            opt(m.median_trial_time_s, 2),
            opt(m.median_dial_in_s, 2),
            opt(m.path_efficiency_pct, 1),
            opt(m.fitts_itr_bps, 2)
        );
    }
    println!("  (x first: hit rate relative to the first copilot listed)");
}
