//! Labelled data for training and evaluation: raw streams with trials, cut into DSP windows.

pub mod labels;
pub mod raw;
pub mod windows;

pub use labels::LabelMap;
pub use raw::{LabelledRaw, Trial};
pub use windows::{WindowSet, WindowSpec, extract};
