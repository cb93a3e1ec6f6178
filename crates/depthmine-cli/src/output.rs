//! Writing results to stdout; a closed pipe (`depthmine … | head`) ends quietly.

use std::io::Write;

use anyhow::Result;

pub fn print_line(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
