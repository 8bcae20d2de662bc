//! Progress on stderr: an indicatif bar on a terminal, plain lines in logs.

use super::args::ProgressMode;
use indicatif::{ProgressBar, ProgressStyle};
use radiant::render::{describe_samples, Progress, RenderObserver};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

pub struct Reporter {
    bar: Option<ProgressBar>,
    plain: bool,
    last_line: Option<Instant>,
}

impl Reporter {
    pub fn new(mode: ProgressMode, time_limit: Option<Duration>) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let (bar, plain) = match mode {
            ProgressMode::None => (false, false),
            ProgressMode::Plain => (false, true),
            ProgressMode::Bar => (true, false),
            ProgressMode::Auto => (terminal, !terminal),
        };
        let bar = bar.then(|| {
            let b = ProgressBar::new(time_limit.map(|t| t.as_millis() as u64).unwrap_or(0));
            let template = if time_limit.is_some() {
                "{elapsed_precise} [{bar:40}] {msg}"
            } else {
                "{elapsed_precise} [{bar:40}] {pos}/{len} passes, eta {eta} {msg}"
            };
            if let Ok(style) = ProgressStyle::with_template(template) {
                b.set_style(style.progress_chars("=> "));
            }
            b
        });
        Reporter {
            bar,
            plain,
            last_line: None,
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl RenderObserver for Reporter {
    fn started(&mut self, plan: &str) {
        if self.plain {
            eprintln!("radiant: {plan}");
        }
    }

    fn progress(&mut self, p: &Progress) {
        if let Some(b) = &self.bar {
            match (p.planned, p.time_limit) {
                (Some(n), _) => {
                    b.set_length(n);
                    b.set_position(p.passes);
                    b.set_message(format!("({} spp)", p.passes * p.samples_per_pass));
                }
                (None, Some(_)) => {
                    b.set_position(p.elapsed.as_millis() as u64);
                    b.set_message(describe_samples(p.passes, p.samples_per_pass));
                }
                _ => {}
            }
        }
        if self.plain {
            // One line every two seconds at most: logs stay readable.
            let due = self
                .last_line
                .map(|t| t.elapsed() >= Duration::from_secs(2))
                .unwrap_or(true);
            let last = p.planned == Some(p.passes);
            if due || last {
                self.last_line = Some(Instant::now());
                match p.planned {
                    Some(n) => eprintln!(
                        "radiant: {}/{n} passes ({} spp), {:.1} s",
                        p.passes,
                        p.passes * p.samples_per_pass,
                        p.elapsed.as_secs_f64()
                    ),
                    None => eprintln!(
                        "radiant: {}, {:.1} s",
                        describe_samples(p.passes, p.samples_per_pass),
                        p.elapsed.as_secs_f64()
                    ),
                }
            }
        }
    }
}
