//! The whole DSP chain of SPEC section 2, streaming: channel selection, artefact flags, filters, Laplacian,
//! normalisation, resampling and the decoder windows cut every stride.

use crate::design::{FilterDesign, design};
use crate::laplacian::Laplacian;
use crate::montage::laplacian_neighbours;
use crate::normalize::RunningRms;
use crate::resample::Resampler;
use crate::sos_bank::SosBank;
use crate::window_ring::WindowRing;
use crate::{DspConfig, DspError};
use aibmi_proto::montage::{normalize_label, position};
use aibmi_proto::{Artefacts, ChannelInfo, ChannelKind, DspInfo, EegWindow, GapReason, StreamGap};

/// Filter taps per side of the resampler per unit of the larger rate factor (40 ms delay at 1000 -> 100 Hz).
const RESAMPLE_HALF_TAPS: usize = 4;

/// The last stage an offline run goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Until {
    /// Steps 1-4: low-pass, high-pass, notches, band-pass.
    Filter,
    /// Step 5: the spatial Laplacian.
    Laplacian,
    /// Step 6: running RMS normalisation.
    Normalize,
    /// Step 7: resampling to the window rate.
    Resample,
}

/// What one pushed chunk produced.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ChainOutput {
    /// Channels flagged in the chunk, if any.
    pub artefacts: Option<Artefacts>,
    /// The gap before this chunk, if its first sample was not the one expected.
    pub gap: Option<StreamGap>,
    /// Windows completed by the chunk (one per stride boundary crossed).
    pub windows: Vec<EegWindow>,
}

/// The streaming DSP chain for one raw stream.
#[derive(Debug, Clone)]
pub struct Chain {
    config: DspConfig,
    rate_hz: f64,
    n_raw: usize,
    /// Raw channels whose values are physiological (EEG, EOG) and get artefact checks.
    checked: Vec<bool>,
    selected: Vec<usize>,
    labels: Vec<String>,
    design: FilterDesign,
    bank: SosBank,
    laplacian: Option<Laplacian>,
    rms: Option<RunningRms>,
    resampler: Resampler,
    ring: WindowRing,
    window_samples: usize,
    stride_raw: u64,
    window_raw: u64,
    /// Raw samples a window stays flagged after the chunk that made a channel bad: the window length
    /// plus the resampler's delay.
    bad_span: u64,
    /// Settling time in raw samples.
    settle_raw: u64,
    /// Windows ending before this raw sample reach into a settling period.
    settled_at: u64,
    expected_next: Option<u64>,
    history_start: u64,
    gap_pending: Option<(u64, GapReason)>,
    bad_until: Vec<u64>,
    frames: Vec<f64>,
    resampled: Vec<f64>,
}

impl Chain {
    /// Builds the chain for a stream. With `decoding_channels`, EOG and trigger channels and the
    /// configured `drop_channels` are dropped (the decoder's input); without, every channel is kept.
    pub fn new(
        config: &DspConfig,
        channels: &[ChannelInfo],
        rate_hz: f64,
        decoding_channels: bool,
    ) -> Result<Chain, DspError> {
        let dropped: Vec<String> = config
            .drop_channels
            .iter()
            .map(|l| normalize_label(l))
            .collect();
        let selected: Vec<usize> = channels
            .iter()
            .enumerate()
            .filter(|(_, ch)| {
                !decoding_channels
                    || (ch.kind == ChannelKind::Eeg
                        && !dropped.contains(&normalize_label(&ch.label)))
            })
            .map(|(i, _)| i)
            .collect();
        if selected.is_empty() {
            return Err(DspError::Config(
                "no channel left after dropping the non-decoding ones".into(),
            ));
        }
        let labels: Vec<String> = selected
            .iter()
            .map(|&i| normalize_label(&channels[i].label))
            .collect();
        let design = design(config, rate_hz)?;
        let n = selected.len();
        let laplacian = config
            .laplacian
            .then(|| Laplacian::new(laplacian_neighbours(&labels, config.laplacian_ring)));
        let window_samples = (config.window_ms * config.window_rate_hz / 1000.0).round() as usize;
        let stride_raw = (config.stride_ms * rate_hz / 1000.0).round() as u64;
        if window_samples == 0 || stride_raw == 0 {
            return Err(DspError::Config(format!(
                "window of {} ms at {} Hz or stride of {} ms at {rate_hz} Hz is empty",
                config.window_ms, config.window_rate_hz, config.stride_ms
            )));
        }
        let mut chain = Chain {
            rate_hz,
            n_raw: channels.len(),
            checked: channels
                .iter()
                .map(|c| matches!(c.kind, ChannelKind::Eeg | ChannelKind::Eog))
                .collect(),
            bank: SosBank::new(design.sections(), n),
            rms: config
                .normalize
                .then(|| RunningRms::new(n, config.normalize_floor)),
            resampler: Resampler::new(rate_hz, config.window_rate_hz, n, RESAMPLE_HALF_TAPS)?,
            ring: WindowRing::new(n, window_samples),
            window_samples,
            stride_raw,
            window_raw: (config.window_ms * rate_hz / 1000.0).round() as u64,
            bad_span: 0,
            settle_raw: (config.settle_ms * rate_hz / 1000.0).round() as u64,
            settled_at: 0,
            expected_next: None,
            history_start: 0,
            gap_pending: None,
            bad_until: vec![0; n],
            frames: Vec::new(),
            resampled: Vec::new(),
            selected,
            labels,
            design,
            laplacian,
            config: config.clone(),
        };
        chain.bad_span = chain.window_raw + chain.resampler.delay_in_samples().ceil() as u64;
        Ok(chain)
    }

    /// The filter design in use (stages and skipped notches, for logging).
    pub fn design(&self) -> &FilterDesign {
        &self.design
    }

    /// Labels of the kept channels, normalised to 10-10 spelling.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// Kept channels whose label has no 10-10 position (the Laplacian leaves them as they are).
    pub fn unplaced_channels(&self) -> Vec<&str> {
        self.labels
            .iter()
            .filter(|l| position(l).is_none())
            .map(|s| s.as_str())
            .collect()
    }

    /// Description of the windows this chain cuts.
    pub fn info(&self) -> DspInfo {
        DspInfo {
            channels: self.labels.clone(),
            rate_hz: self.config.window_rate_hz,
            window_samples: self.window_samples as u32,
            raw_rate_hz: self.rate_hz,
            delay_ms: self.resampler.delay_in_samples() / self.rate_hz * 1000.0,
        }
    }

    /// Sample index the next chunk is expected to start at, once anything was pushed.
    pub fn expected_next(&self) -> Option<u64> {
        self.expected_next
    }

    /// Tells a fresh chain that a previous instance processed everything before `next_sample` and then
    /// died: the next chunk is reported as a gap caused by a restart, even if no sample is missing.
    pub fn resume_after_restart(&mut self, next_sample: u64) {
        self.expected_next = Some(next_sample);
        self.gap_pending = Some((next_sample, GapReason::Restart));
    }

    fn reset_history(&mut self, at: u64) {
        self.bank.reset();
        self.resampler.reset();
        self.ring.reset();
        self.history_start = at;
        self.settled_at = at + self.settle_raw + self.window_raw;
        if let Some(rms) = &mut self.rms {
            if rms.count() > 0 {
                rms.freeze_for(self.settle_raw);
            } else {
                rms.restart_after(self.settle_raw);
            }
        }
    }

    /// Runs the stages up to `until` over frame-major `frames` (one whole recording); returns the output
    /// frames (resampled for [`Until::Resample`]) and their rate.
    pub fn run_offline(&mut self, frames: &[f64], until: Until) -> (Vec<f64>, f64) {
        let kept = self.select(frames);
        let mut x = kept;
        self.filter_stages(&mut x, until);
        if until < Until::Resample {
            return (x, self.rate_hz);
        }
        let mut out = Vec::new();
        self.resampler.process(&x, &mut out);
        (out, self.config.window_rate_hz)
    }

    fn select(&self, frames: &[f64]) -> Vec<f64> {
        if self.selected.len() == self.n_raw {
            return frames.to_vec();
        }
        frames
            .chunks_exact(self.n_raw)
            .flat_map(|f| self.selected.iter().map(move |&i| f[i]))
            .collect()
    }

    fn filter_stages(&mut self, x: &mut [f64], until: Until) {
        self.bank.process(x);
        if until >= Until::Laplacian
            && let Some(l) = &mut self.laplacian
        {
            l.process(x);
        }
        if until >= Until::Normalize
            && let Some(n) = &mut self.rms
        {
            n.process(x);
        }
    }

    /// Pushes one raw chunk (frame-major, all stream channels) and returns what it produced. A chunk that
    /// does not start where the previous one ended restarts the filters and is reported as a gap.
    pub fn push(&mut self, first_sample: u64, samples: &[f32]) -> Result<ChainOutput, DspError> {
        if !samples.len().is_multiple_of(self.n_raw) {
            return Err(DspError::Shape(format!(
                "{} values are not whole {}-channel frames",
                samples.len(),
                self.n_raw
            )));
        }
        let n_frames = samples.len() / self.n_raw;
        let mut output = ChainOutput::default();
        if let Some(expected) = self.expected_next
            && first_sample < expected
            && self.gap_pending.is_none()
        {
            return Err(DspError::Shape(format!(
                "chunk starts at sample {first_sample}, before {expected} which was already processed"
            )));
        }
        if let Some(expected) = self.expected_next
            && (expected != first_sample || self.gap_pending.is_some())
        {
            let reason = match self.gap_pending.take() {
                Some((_, r)) => r,
                None => GapReason::MissingInput,
            };
            output.gap = Some(StreamGap {
                stream: aibmi_proto::keys::DSP_WINDOW.suffix.to_string(),
                from_sample: expected.min(first_sample),
                to_sample: first_sample,
                reason,
            });
            self.reset_history(first_sample);
        } else if self.expected_next.is_none() {
            self.history_start = first_sample;
            self.settled_at = first_sample + self.settle_raw + self.window_raw;
            if let Some(rms) = &mut self.rms {
                rms.restart_after(self.settle_raw);
            }
        }
        let end = first_sample + n_frames as u64;
        self.expected_next = Some(end);

        output.artefacts = self.flag_and_convert(first_sample, samples, n_frames);
        let mut frames = std::mem::take(&mut self.frames);
        // cut the chunk at stride boundaries so every window ends exactly on one
        let c = self.selected.len();
        let mut at = first_sample;
        let mut offset = 0usize;
        while at < end {
            let boundary = (at / self.stride_raw + 1) * self.stride_raw;
            let stop = boundary.min(end);
            let len = (stop - at) as usize;
            let part = &mut frames[offset * c..(offset + len) * c];
            self.filter_stages(part, Until::Normalize);
            if let Some(over) = self.over_threshold(part) {
                let a = output
                    .artefacts
                    .get_or_insert_with(|| empty_artefacts(first_sample, n_frames));
                for i in over {
                    a.over_threshold.push(self.selected[i] as u16);
                    // flagged before the window this part completes is cut
                    self.bad_until[i] = self.bad_until[i].max(stop + self.bad_span);
                }
            }
            self.resampled.clear();
            self.resampler.process(part, &mut self.resampled);
            self.ring.push(&self.resampled);
            if stop == boundary
                && let Some(samples) = self.ring.window_channel_major()
            {
                let bad_channels = (0..c)
                    .filter(|&i| self.bad_until[i] > stop)
                    .map(|i| i as u16)
                    .collect();
                output.windows.push(EegWindow {
                    end_sample: stop,
                    n_channels: c as u16,
                    n_samples: self.window_samples as u16,
                    samples,
                    bad_channels,
                    after_gap: stop < self.settled_at,
                });
            }
            offset += len;
            at = stop;
        }
        self.frames = frames;
        if let Some(a) = &mut output.artefacts {
            a.over_threshold.sort_unstable();
            a.over_threshold.dedup();
        }
        Ok(output)
    }

    /// Fills `self.frames` with the selected channels as f64 (non-finite values replaced by 0) and flags
    /// non-finite and flat raw channels. One frame-major pass, so the loops run across channels.
    fn flag_and_convert(
        &mut self,
        first_sample: u64,
        samples: &[f32],
        n_frames: usize,
    ) -> Option<Artefacts> {
        let c = self.n_raw;
        let mut lo = vec![f32::INFINITY; c];
        let mut hi = vec![f32::NEG_INFINITY; c];
        let mut bad = vec![false; c];
        for frame in samples.chunks_exact(c) {
            for (((v, lo), hi), bad) in frame
                .iter()
                .zip(lo.iter_mut())
                .zip(hi.iter_mut())
                .zip(bad.iter_mut())
            {
                *bad |= !v.is_finite();
                *lo = lo.min(*v);
                *hi = hi.max(*v);
            }
        }
        let mut non_finite = Vec::new();
        let mut flat = Vec::new();
        for ch in (0..c).filter(|&ch| self.checked[ch]) {
            if bad[ch] {
                non_finite.push(ch as u16);
            } else if n_frames >= 2 && ((hi[ch] - lo[ch]) as f64) < self.config.flat_ptp {
                flat.push(ch as u16);
            }
        }
        let end = first_sample + n_frames as u64;
        for (i, &raw) in self.selected.iter().enumerate() {
            if (bad[raw] && self.checked[raw]) || flat.contains(&(raw as u16)) {
                self.bad_until[i] = self.bad_until[i].max(end + self.bad_span);
            }
        }
        self.frames.clear();
        self.frames.reserve(n_frames * self.selected.len());
        for frame in samples.chunks_exact(c) {
            self.frames.extend(self.selected.iter().map(|&i| {
                let v = frame[i];
                if v.is_finite() { v as f64 } else { 0.0 }
            }));
        }
        (!non_finite.is_empty() || !flat.is_empty()).then(|| Artefacts {
            non_finite,
            flat,
            ..empty_artefacts(first_sample, n_frames)
        })
    }

    /// Kept-channel indices whose filtered amplitude exceeds the threshold. With normalisation on, the
    /// normalised signal is scaled back by the running RMS, so the threshold is in the input's unit.
    fn over_threshold(&self, part: &[f64]) -> Option<Vec<usize>> {
        let c = self.selected.len();
        let mut peak = vec![0.0f64; c];
        for frame in part.chunks_exact(c) {
            for (p, v) in peak.iter_mut().zip(frame) {
                *p = p.max(v.abs());
            }
        }
        let threshold = self.config.amplitude_threshold;
        let over: Vec<usize> = (0..c)
            .filter(|&i| peak[i] * self.rms.as_ref().map_or(1.0, |r| r.rms(i)) > threshold)
            .collect();
        (!over.is_empty()).then_some(over)
    }
}

fn empty_artefacts(first_sample: u64, n_frames: usize) -> Artefacts {
    Artefacts {
        first_sample,
        n_frames: n_frames as u32,
        non_finite: vec![],
        flat: vec![],
        over_threshold: vec![],
    }
}
