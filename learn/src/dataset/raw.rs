//! Labelled raw EEG: a stream's frames and its cued trials, from an EDF file (annotations + label map),
//! a recording (the referee's prompts, else the trigger channel) or the simulated participant (its open-loop schedule).

use std::path::Path;

use crate::error::{LearnError, Within};
use aibmi_amplifier::edf::read_edf;
use aibmi_amplifier::sim::Profile;
use aibmi_amplifier::sim_source::SimSource;
use aibmi_amplifier::source::{ReadOutcome, Source};
use aibmi_decoder::state::Action;
use aibmi_proto::{AnyMessage, ChannelKind, StreamInfo, TaskState};

use super::labels::LabelMap;

/// One cued trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// First raw sample of the cue.
    pub start: u64,
    /// One past the last raw sample.
    pub end: u64,
    /// The prompted class.
    pub class: Action,
}

/// A stream's raw frames and trials.
#[derive(Debug, Clone)]
pub struct LabelledRaw {
    /// Where it came from (file name or `sim:...`).
    pub name: String,
    /// Channels and rate.
    pub info: StreamInfo,
    /// Frame-major samples.
    pub frames: Vec<f32>,
    /// The cued trials, in time order.
    pub trials: Vec<Trial>,
}

/// Trials from a trigger channel: runs of the same non-zero code (1 left, 2 right, 3 both/up, 4 feet/down).
pub fn trials_from_trigger(frames: &[f32], n_channels: usize, trigger: usize) -> Vec<Trial> {
    let class_of = |code: f32| match code.round() as i32 {
        1 => Some(Action::Left),
        2 => Some(Action::Right),
        3 => Some(Action::Up),
        4 => Some(Action::Down),
        _ => None,
    };
    let mut trials = Vec::new();
    let mut current: Option<(u64, Action)> = None;
    let n = frames.len() / n_channels;
    for i in 0..=n {
        let class = if i < n {
            class_of(frames[i * n_channels + trigger])
        } else {
            None
        };
        match (current, class) {
            (Some((_, a)), Some(b)) if a == b => {}
            (cur, next) => {
                if let Some((start, class)) = cur {
                    trials.push(Trial {
                        start,
                        end: i as u64,
                        class,
                    });
                }
                current = next.map(|c| (i as u64, c));
            }
        }
    }
    trials
}

/// Trials as the task referee prompted them (`task/state` messages in sample order): each run of
/// screens showing the same trial's prompt is one trial, labelled with the prompt. These are the study's
/// labels (what was asked), whatever the participant did.
pub fn trials_from_task_states(states: &[TaskState]) -> Vec<Trial> {
    let mut trials = Vec::new();
    let mut current: Option<(u64, u32, u8)> = None;
    let last_end = states.last().map_or(0, |s| s.end_sample);
    for s in states.iter().map(Some).chain(std::iter::once(None)) {
        let key = s.and_then(|s| s.prompted.filter(|_| !s.rest).map(|p| (s.trial, p)));
        match (current, key) {
            (Some((_, t, p)), Some((t2, p2))) if t == t2 && p == p2 => {}
            (cur, next) => {
                // the last run ends with the last screen
                if let Some((start, _, p)) = cur
                    && let Some(class) = Action::from_output_index(p as usize)
                {
                    trials.push(Trial {
                        start,
                        end: s.map_or(last_end, |s| s.end_sample),
                        class,
                    });
                }
                current = next.and_then(|(t, p)| s.map(|s| (s.end_sample, t, p)));
            }
        }
    }
    trials
}

/// The action that points at a target (its dominant axis; the x axis on a diagonal).
pub fn action_toward(target: [f64; 2]) -> Action {
    if target[0].abs() + 1e-9 >= target[1].abs() {
        if target[0] >= 0.0 {
            Action::Right
        } else {
            Action::Left
        }
    } else if target[1] > 0.0 {
        Action::Up
    } else {
        Action::Down
    }
}

fn is_diagonal(t: [f64; 2]) -> bool {
    (t[0].abs() - t[1].abs()).abs() < 0.25 * t[0].hypot(t[1])
}

/// Center-out trials labelled by where their radial target is (the action pointing at it): what a decoder
/// trained on center-out data learns, eye movements toward the target included. A diagonal target has no
/// single action (the user alternates two), so its trials are left out.
pub fn trials_from_targets(states: &[TaskState]) -> Vec<Trial> {
    let mut trials: Vec<Trial> = Vec::new();
    let mut current: Option<(u64, u32, [f64; 2])> = None;
    let last_end = states.last().map_or(0, |s| s.end_sample);
    for s in states.iter().map(Some).chain(std::iter::once(None)) {
        let key = s.and_then(|s| {
            s.target
                .filter(|t| t[0].hypot(t[1]) > 1e-6 && !s.done)
                .map(|t| (s.trial, *t))
        });
        match (current, key) {
            (Some((_, trial, _)), Some((t2, _))) if trial == t2 => {}
            (cur, next) => {
                if let Some((start, _, target)) = cur
                    && !is_diagonal(target)
                {
                    trials.push(Trial {
                        start,
                        end: s.map_or(last_end, |s| s.end_sample),
                        class: action_toward(target),
                    });
                }
                current = next.and_then(|(t, g)| s.map(|s| (s.end_sample, t, g)));
            }
        }
    }
    trials
}

fn trigger_index(info: &StreamInfo) -> Option<usize> {
    info.channels
        .iter()
        .position(|c| c.kind == ChannelKind::Trigger)
}

/// An EDF+ file with trials from its annotations through `labels`.
pub fn from_edf(path: &Path, labels: &LabelMap) -> Result<LabelledRaw, LearnError> {
    let rec = read_edf(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let rate = rec.info.rate_hz;
    let trials: Vec<Trial> = rec
        .annotations
        .iter()
        .filter_map(|a| {
            let class = labels.class_of(&name, &a.text)?;
            let start = (a.onset_s * rate).round() as u64;
            let end = ((a.onset_s + a.duration_s) * rate).round() as u64;
            (end > start).then_some(Trial { start, end, class })
        })
        .collect();
    if trials.is_empty() {
        return Err(LearnError::Data(format!(
            "{name}: no annotation maps to a class (annotations: {:?})",
            {
                let mut t: Vec<&str> = rec.annotations.iter().map(|a| a.text.as_str()).collect();
                t.sort();
                t.dedup();
                t
            }
        )));
    }
    Ok(LabelledRaw {
        name,
        frames: rec.data.iter().map(|v| *v as f32).collect(),
        info: rec.info,
        trials,
    })
}

/// A recording (MCAP) of a session: its raw stream and trials from the trigger channel.
pub fn from_recording(path: &Path) -> Result<LabelledRaw, LearnError> {
    from_recording_labelled(path, false)
}

/// A recording whose trials are labelled by their radial target's direction ([`trials_from_targets`])
/// when `by_target`, else as [`from_recording`] does.
pub fn from_recording_labelled(path: &Path, by_target: bool) -> Result<LabelledRaw, LearnError> {
    let mut info: Option<StreamInfo> = None;
    let mut frames = Vec::new();
    let mut next: Option<u64> = None;
    let mut states: Vec<TaskState> = Vec::new();
    aibmi_recorder::reader::read_recording(path, |m| match m.message.body {
        AnyMessage::StreamInfo(i) if info.is_none() => info = Some(i),
        AnyMessage::RawChunk(c) if next.is_none_or(|n| c.first_sample == n) => {
            next = Some(c.first_sample + c.n_frames() as u64);
            frames.extend_from_slice(&c.samples);
        }
        AnyMessage::TaskState(s) if states.last().is_none_or(|l| l.end_sample < s.end_sample) => {
            states.push(s)
        }
        _ => {}
    })
    .within(|| format!("reading {}", path.display()))?;
    let info = info.ok_or_else(|| {
        LearnError::Data(format!("{}: no eeg/info in the recording", path.display()))
    })?;
    // the referee's prompts when it was recorded, the trigger channel otherwise
    let n_frames = (frames.len() / info.channels.len().max(1)) as u64;
    let labelled = if by_target {
        trials_from_targets(&states)
    } else {
        trials_from_task_states(&states)
    };
    let mut trials: Vec<Trial> = labelled.into_iter().filter(|t| t.end <= n_frames).collect();
    if trials.is_empty() {
        let trigger = trigger_index(&info).ok_or_else(|| {
            LearnError::Data(format!(
                "{}: no task prompts and no trigger channel to label trials",
                path.display()
            ))
        })?;
        trials = trials_from_trigger(&frames, info.channels.len(), trigger);
    }
    Ok(LabelledRaw {
        name: path.display().to_string(),
        info,
        frames,
        trials,
    })
}

/// `minutes` of the simulated participant doing the open-loop task (20 s trials, 2 s rest).
pub fn from_sim(
    profile: &str,
    seed: u64,
    day: u32,
    minutes: f64,
) -> Result<LabelledRaw, LearnError> {
    let p = Profile::resolve(profile)?;
    let mut src = SimSource::new(p, seed, day, 60.0, minutes * 60.0);
    let info = src.info().clone();
    let mut frames = Vec::new();
    loop {
        match src.read(1000, &mut frames)? {
            ReadOutcome::End => break,
            ReadOutcome::Frames(_) | ReadOutcome::Pending => {}
        }
    }
    let trigger = trigger_index(&info)
        .ok_or_else(|| LearnError::Data("the simulated stream has no trigger channel".into()))?;
    let trials = trials_from_trigger(&frames, info.channels.len(), trigger);
    Ok(LabelledRaw {
        name: format!("sim:{profile}:seed{seed}:day{day}"),
        info,
        frames,
        trials,
    })
}

/// Any of the above by argument: `sim:PROFILE[:SEED[:MINUTES]]`, a `.mcap` recording, `targets:REC.mcap`
/// (a center-out recording labelled by target direction), or an EDF file.
pub fn load(spec: &str, labels: &LabelMap) -> Result<LabelledRaw, LearnError> {
    if let Some(path) = spec.strip_prefix("targets:") {
        return from_recording_labelled(Path::new(path), true);
    }
    if let Some(rest) = spec.strip_prefix("sim:") {
        let mut parts = rest.split(':');
        let profile = parts.next().unwrap_or("healthy");
        let seed = parts
            .next()
            .map(str::parse)
            .transpose()
            .map_err(|e| LearnError::Config(format!("{spec}: sim seed: {e}")))?
            .unwrap_or(1);
        let minutes = parts
            .next()
            .map(str::parse)
            .transpose()
            .map_err(|e| LearnError::Config(format!("{spec}: sim minutes: {e}")))?
            .unwrap_or(20.0);
        return from_sim(profile, seed, 0, minutes);
    }
    let path = Path::new(spec);
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("mcap") => from_recording(path),
        Some("edf") | Some("bdf") => from_edf(path, labels),
        _ => Err(LearnError::Config(format!(
            "{spec}: expected an .edf/.bdf file, an .mcap recording or sim:PROFILE[:SEED[:MINUTES]]"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trigger_runs_become_trials() {
        // 2 channels, trigger second: rest, left x3, rest, feet x2
        let codes = [0.0, 1.0, 1.0, 1.0, 0.0, 4.0, 4.0];
        let frames: Vec<f32> = codes.iter().flat_map(|c| [0.5, *c]).collect();
        let t = trials_from_trigger(&frames, 2, 1);
        assert_eq!(
            t,
            vec![
                Trial {
                    start: 1,
                    end: 4,
                    class: Action::Left
                },
                Trial {
                    start: 5,
                    end: 7,
                    class: Action::Down
                }
            ]
        );
    }

    fn screen(end: u64, trial: u32, prompted: Option<u8>, rest: bool) -> TaskState {
        TaskState {
            end_sample: end,
            task: aibmi_proto::task_kind::DECORRELATED,
            trial,
            cursor: Default::default(),
            target: None,
            target_diameter: 0.0,
            avoid: Vec::new(),
            prompted,
            rest,
            adapt: false,
            trial_end: false,
            sync: false,
            done: false,
        }
    }

    #[test]
    fn prompted_screens_become_trials_even_when_a_prompt_repeats() {
        // trial 0 and 1 both prompt "up" back to back; then a rest screen; then trial 2 "left"
        let states = vec![
            screen(950, 0, Some(2), false),
            screen(1000, 0, Some(2), false),
            screen(8000, 1, Some(2), false),
            screen(15000, 2, None, true),
            screen(16000, 2, Some(0), false),
            screen(17000, 2, Some(0), false),
        ];
        let t = trials_from_task_states(&states);
        assert_eq!(
            t,
            vec![
                Trial {
                    start: 950,
                    end: 8000,
                    class: Action::Up
                },
                Trial {
                    start: 8000,
                    end: 15000,
                    class: Action::Up
                },
                Trial {
                    start: 16000,
                    end: 17000,
                    class: Action::Left
                },
            ]
        );
    }

    #[test]
    fn center_out_trials_are_labelled_by_their_target_direction() {
        let co = |end: u64, trial: u32, target: [f64; 2]| TaskState {
            task: aibmi_proto::task_kind::CENTER_OUT,
            target: Some(target.into()),
            ..screen(end, trial, None, false)
        };
        let states = vec![
            co(950, 0, [0.0, 0.7]),
            co(1000, 0, [0.0, 0.7]),
            co(5000, 1, [0.0, 0.0]),
            co(7000, 2, [-0.49, -0.49]),
            co(9000, 3, [0.0, 0.0]),
            co(11000, 4, [-0.7, 0.0]),
            co(12000, 5, [0.0, 0.0]),
        ];
        assert_eq!(
            trials_from_targets(&states),
            vec![
                Trial {
                    start: 950,
                    end: 5000,
                    class: Action::Up
                },
                Trial {
                    start: 11000,
                    end: 12000,
                    class: Action::Left
                },
            ],
            "the diagonal target's trial is left out"
        );
        assert_eq!(
            action_toward([0.49, -0.49]),
            Action::Right,
            "diagonals take the x axis"
        );
        assert_eq!(action_toward([0.0, -0.7]), Action::Down);
    }
}
