//! The one interface every amplifier source implements.

use aibmi_proto::StreamInfo;

/// What a read gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadOutcome {
    /// This many frames were appended.
    Frames(usize),
    /// Nothing available yet: a live device (ask again shortly) or a participant waiting for the screen
    /// (ask again when a task state arrives).
    Pending,
    /// The source has no more samples.
    End,
}

/// Why a source failed.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The file, library or device could not be opened.
    #[error("cannot open source: {0}")]
    Open(String),
    /// Reading failed.
    #[error("read failed: {0}")]
    Read(String),
    /// The simulated participant's profile could not be had.
    #[error(transparent)]
    Profile(#[from] crate::sim::ProfileError),
}

/// A stream of raw multichannel samples.
pub trait Source: Send {
    /// The stream's description (channels, rate).
    fn info(&self) -> &StreamInfo;

    /// Appends up to `max_frames` frames (frame-major, `info().channels.len()` values each) to `out`.
    fn read(&mut self, max_frames: usize, out: &mut Vec<f32>) -> Result<ReadOutcome, SourceError>;

    /// True for sources that deliver in real time by themselves (a live amplifier); false for those that
    /// can run as fast as the CPU allows (simulation, file replay).
    fn is_live(&self) -> bool {
        false
    }

    /// True for sources that act on the task referee's screen (the simulated participant in a task):
    /// the amplifier then subscribes to `task/state` and hands every state to [`Source::observe`].
    fn follows_task(&self) -> bool {
        false
    }

    /// A screen from the task referee (only called when [`Source::follows_task`]).
    fn observe(&mut self, _state: &aibmi_proto::TaskState) {}

    /// The loop lost its messages (a lab host was lost and its share restarted): a source that follows
    /// the task may deliver `samples` more samples on the newest screen it has, so that the restarted
    /// actors get a window's worth. Others ignore it.
    fn release(&mut self, _samples: u64) {}

    /// A copy of the source in its present state, which goes on exactly as this one would: what a
    /// restarted amplifier continues from. `None` (the default) for a source that cannot be copied (a
    /// device, a file): a restarted amplifier then re-reads a replayable source up to where it stood.
    fn snapshot(&self) -> Option<Box<dyn Source>> {
        None
    }
}
