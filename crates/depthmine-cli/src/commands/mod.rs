//! One module per subcommand, each with a `run()`.

pub mod features_args;
pub mod match_pair;
pub mod qanet;
pub mod reconstruct;
pub mod synth;
pub mod two_view;
