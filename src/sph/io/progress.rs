//! Progress of a run on stderr: a bar on a terminal; where stderr is a file (`nohup`, SLURM's
//! `--error`), one plain line per interval instead, since a bar's redraws never reach a log.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// Wall time between two progress lines when stderr is not a terminal.
pub const LINE_INTERVAL: Duration = Duration::from_secs(60);

/// Where a run's progress goes.
pub struct Progress {
    kind: Kind,
}

enum Kind {
    Hidden,
    Bar(indicatif::ProgressBar),
    Lines {
        out: Box<dyn Write + Send>,
        every: Duration,
        start: Instant,
        last: Instant,
    },
}

impl Progress {
    /// Progress on stderr: nothing unless `shown`; a bar on a terminal; otherwise a line every
    /// [`LINE_INTERVAL`].
    pub fn stderr(shown: bool) -> Self {
        Self::stderr_every(shown, LINE_INTERVAL)
    }

    /// As [`Progress::stderr`], with lines at most every `every` (zero: one per update, for
    /// progress that moves in rare events, such as the runs of a campaign).
    pub fn stderr_every(shown: bool, every: Duration) -> Self {
        if !shown {
            return Self { kind: Kind::Hidden };
        }
        if !std::io::stderr().is_terminal() {
            return Self::lines(Box::new(std::io::stderr()), every);
        }
        Self {
            kind: Kind::Bar(new_bar()),
        }
    }

    /// Plain lines to `out`, at most one per `every` of wall time (the first after `every`).
    pub fn lines(out: Box<dyn Write + Send>, every: Duration) -> Self {
        let now = Instant::now();
        Self {
            kind: Kind::Lines {
                out,
                every,
                start: now,
                last: now,
            },
        }
    }

    /// Reports the state: `fraction` of the run done (`None` where it is not known, as in the
    /// relaxation) and a message, formatted only when it is shown.
    pub fn update(&mut self, fraction: Option<f64>, message: impl FnOnce() -> String) {
        match &mut self.kind {
            Kind::Hidden => {}
            Kind::Bar(b) => {
                if let Some(f) = fraction {
                    b.set_position((f.clamp(0.0, 1.0) * 1e6) as u64);
                }
                b.set_message(message());
            }
            Kind::Lines {
                out,
                every,
                start,
                last,
            } => {
                let now = Instant::now();
                if now.duration_since(*last) < *every {
                    return;
                }
                *last = now;
                let s = now.duration_since(*start).as_secs();
                let done = fraction.map_or(String::new(), |f| format!("{:5.1} % ", 100.0 * f));
                // Progress is best effort: a closed stderr must not stop the run.
                let _ = writeln!(
                    out,
                    "[{:02}:{:02}:{:02}] {done}{}",
                    s / 3600,
                    s / 60 % 60,
                    s % 60,
                    message()
                );
            }
        }
    }

    /// A message of its own, such as a failure: printed above the bar, or as a line at once.
    /// Nothing when hidden.
    pub fn note(&mut self, text: &str) {
        match &mut self.kind {
            Kind::Hidden => {}
            Kind::Bar(b) => b.suspend(|| eprintln!("{text}")),
            Kind::Lines { out, .. } => {
                let _ = writeln!(out, "{text}");
            }
        }
    }

    /// Ends this phase and starts the next (relaxation, then the run): a new bar on a
    /// terminal; lines go on with the same elapsed clock, and the next line comes after the
    /// interval as usual.
    pub fn next_phase(self) -> Self {
        let kind = match self.kind {
            Kind::Hidden => Kind::Hidden,
            Kind::Bar(b) => {
                b.finish_and_clear();
                Kind::Bar(new_bar())
            }
            lines @ Kind::Lines { .. } => lines,
        };
        Self { kind }
    }

    /// The phase ended normally: the bar is cleared (lines stay as written).
    pub fn finish(&self) {
        if let Kind::Bar(b) = &self.kind {
            b.finish_and_clear();
        }
    }

    /// The run failed: the bar stays on screen as it was.
    pub fn abandon(&self) {
        if let Kind::Bar(b) = &self.kind {
            b.abandon();
        }
    }
}

/// The terminal bar: fraction done in millionths, elapsed time and ETA; it ticks on its own,
/// so the clock moves between updates.
fn new_bar() -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(1_000_000);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {percent:>3}% ETA {eta_precise} {msg}",
    ) {
        b.set_style(style.progress_chars("=> "));
    }
    b.enable_steady_tick(Duration::from_millis(500));
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A writer whose bytes the test can read back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Shared {
        fn text(&self) -> String {
            String::from_utf8(self.0.lock().unwrap().clone()).unwrap()
        }
    }

    #[test]
    fn lines_carry_elapsed_time_fraction_and_message() {
        let sink = Shared::default();
        let mut p = Progress::lines(Box::new(sink.clone()), Duration::ZERO);
        p.update(Some(0.25), || "t = 1 s".into());
        p.update(None, || "relaxation".into());
        let text = sink.text();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert!(lines[0].starts_with("[00:00:00]"), "{text}");
        assert!(lines[0].ends_with(" 25.0 % t = 1 s"), "{text}");
        assert!(lines[1].ends_with("] relaxation"), "{text}");
    }

    #[test]
    fn lines_wait_for_the_interval_and_hidden_formats_nothing() {
        let sink = Shared::default();
        let mut p = Progress::lines(Box::new(sink.clone()), Duration::from_secs(3600));
        p.update(Some(0.5), || unreachable!("formatted before the interval"));
        assert!(sink.text().is_empty());
        let mut hidden = Progress::stderr(false);
        hidden.update(Some(0.5), || unreachable!("formatted while hidden"));
        hidden.note("not shown");
    }

    #[test]
    fn the_next_phase_keeps_the_clock_and_notes_are_written_at_once() {
        let sink = Shared::default();
        let p = Progress::lines(Box::new(sink.clone()), Duration::from_millis(1100));
        std::thread::sleep(Duration::from_millis(1150));
        let mut p = p.next_phase();
        p.note("run 3 failed");
        p.update(Some(0.1), || "t = 2 s".into());
        let text = sink.text();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert_eq!(lines[0], "run 3 failed");
        assert!(lines[1].ends_with("]  10.0 % t = 2 s"), "{text}");
        // The clock went on from the first phase's start (≥ 1 s), it did not restart at 0.
        let secs: u64 = lines[1][7..9].parse().unwrap();
        assert!(lines[1].starts_with("[00:00:") && secs >= 1, "{text}");
    }
}
