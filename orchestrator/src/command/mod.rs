//! One module per subcommand.

pub mod report;
pub mod simulate;
pub mod spawn;
pub mod string_stability;
pub mod tool;
