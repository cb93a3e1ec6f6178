//! Exit codes: 0 success (a rejected reconstruction is a result, not a failure),
//! 1 an unexpected failure, 2 bad input or usage, 3 a mining run in which some inputs failed.

use std::fmt;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitStatus {
    Success,
    /// Exit code [`CliError::SOME_INPUTS_FAILED`].
    SomeInputsFailed,
}

/// Error class that decides the exit code.
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub error: anyhow::Error,
}

impl CliError {
    pub const BAD_INPUT: u8 = 2;
    /// `mine`: the run finished, but some inputs could not be processed (see failures.jsonl).
    pub const SOME_INPUTS_FAILED: u8 = 3;

    pub fn bad_input(error: anyhow::Error) -> Self {
        Self {
            code: Self::BAD_INPUT,
            error,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for CliError {}
