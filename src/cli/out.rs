//! Writing to stdout and stderr: a closed pipe (`| head`) ends quietly, any other failure
//! is one line on stderr and exit 2; never a panic, never exit 0 when output was lost.

use std::io::{ErrorKind, Write};
use std::process::ExitCode;

/// The two output streams of one command, and whether anything written to them was lost.
#[derive(Default)]
pub struct Out {
    /// stdout, stderr: the reader went away (a closed pipe); later writes are skipped.
    closed: [bool; 2],
    /// The first failure other than a closed pipe.
    lost: Option<std::io::Error>,
}

impl Out {
    pub fn stdout(&mut self, text: &str) {
        let w = std::io::stdout();
        self.write(0, &mut w.lock(), text);
    }

    pub fn stderr(&mut self, text: &str) {
        let w = std::io::stderr();
        self.write(1, &mut w.lock(), text);
    }

    fn write(&mut self, i: usize, w: &mut dyn Write, text: &str) {
        if self.closed[i] {
            return;
        }
        match w.write_all(text.as_bytes()).and_then(|()| w.flush()) {
            Ok(()) => {}
            Err(e) if e.kind() == ErrorKind::BrokenPipe => self.closed[i] = true,
            Err(e) => {
                self.lost.get_or_insert(e);
            }
        }
    }

    /// The exit code: `code`, or 2 (after one line on stderr) when output was lost for
    /// another reason than a closed pipe.
    pub fn finish(self, code: ExitCode) -> ExitCode {
        match self.lost {
            None => code,
            Some(e) => {
                let _ = writeln!(std::io::stderr(), "error: cannot write the output: {e}");
                ExitCode::from(2)
            }
        }
    }
}
