//! One module per subcommand.

pub mod bench;
pub mod dsp;
pub mod lsl;
pub mod record;
pub mod run;
