//! One module per subcommand, each with a `run()`.

pub mod demo;
pub mod depth;
pub mod export;
pub mod features_args;
pub mod match_pair;
pub mod merge;
pub mod mine;
pub mod qanet;
pub mod reconstruct;
pub mod synth;
pub mod two_view;
pub mod view;
