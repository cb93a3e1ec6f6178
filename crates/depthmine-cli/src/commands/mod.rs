//! One module per subcommand, each with a `run()`.

pub mod two_view;
