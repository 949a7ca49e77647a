//! The bake's progress on the console (stderr): in a terminal, an overall bar over a batch's
//! scenes and one bar for the running stage (total, rate, ETA), each finished stage leaving a
//! line with its time and rate; elsewhere (a log, CI) plain lines only: one every
//! [`PLAIN_EVERY`] while a stage runs (done, total, rate, ETA) and one when it ends.
//! `--quiet`: nothing.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use lightbake_solver::progress::Progress;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a plain-line stage reports while it runs.
pub const PLAIN_EVERY: Duration = Duration::from_secs(10);

/// Where the progress goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Bars (stderr is a terminal).
    Bars,
    /// Plain lines (stderr is a file or a pipe).
    Plain,
    /// Nothing (`--quiet`).
    Quiet,
}

impl Mode {
    /// Bars where stderr is a terminal, else plain lines; nothing under `quiet`.
    pub fn detect(quiet: bool) -> Mode {
        if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bars
        } else {
            Mode::Plain
        }
    }
}

struct Stage {
    name: String,
    total: u64,
    unit: &'static str,
    start: Instant,
    bar: Option<ProgressBar>,
}

/// The console front end of [`Progress`], with a batch's scenes around the stages.
pub struct Console {
    mode: Mode,
    multi: MultiProgress,
    overall: Option<ProgressBar>,
    stage: Mutex<Option<Stage>>,
    pos: AtomicU64,
    last_plain: Mutex<Instant>,
}

impl Console {
    /// A console for a batch of `scenes` scenes.
    pub fn new(mode: Mode, scenes: usize) -> Console {
        let multi = MultiProgress::with_draw_target(if mode == Mode::Bars {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        });
        let overall = (mode == Mode::Bars && scenes > 1).then(|| {
            let b = multi.add(ProgressBar::new(scenes as u64));
            b.set_style(ProgressStyle::with_template("{prefix:>16} [{bar:30.green}] {pos}/{len} scenes  {elapsed} (ETA {eta})  {msg}").unwrap().progress_chars("=> "));
            b.set_prefix("batch");
            b
        });
        Console {
            mode,
            multi,
            overall,
            stage: Mutex::new(None),
            pos: AtomicU64::new(0),
            last_plain: Mutex::new(Instant::now()),
        }
    }

    /// Prints a line above the bars (stderr), or nothing under `--quiet`.
    pub fn line(&self, s: String) {
        match self.mode {
            Mode::Bars => {
                let _ = self.multi.println(s);
            }
            Mode::Plain => eprintln!("{s}"),
            Mode::Quiet => {}
        }
    }

    /// Scene `i` of `n` starts.
    pub fn scene_begin(&self, i: usize, n: usize, name: &str) {
        self.line(format!("[{}/{n}] {name}", i + 1));
        if let Some(b) = &self.overall {
            b.set_message(name.to_string());
        }
    }

    /// The current scene is done (baked, skipped or failed).
    pub fn scene_end(&self) {
        self.end();
        if let Some(b) = &self.overall {
            b.inc(1);
        }
    }

    /// Clears the bars.
    pub fn finish(&self) {
        self.end();
        if let Some(b) = &self.overall {
            b.finish_and_clear();
        }
        let _ = self.multi.clear();
    }
}

/// `1234567` as `1.23M`.
pub fn si(x: f64) -> String {
    let (v, s) = if x >= 1e9 {
        (x / 1e9, "G")
    } else if x >= 1e6 {
        (x / 1e6, "M")
    } else if x >= 1e3 {
        (x / 1e3, "k")
    } else {
        (x, "")
    };
    // Three decimals at most, trailing zeros dropped ("{:.3}" always has a point to stop at).
    let t = format!("{v:.3}");
    format!("{}{s}", t.trim_end_matches('0').trim_end_matches('.'))
}

fn rate(done: u64, secs: f64, unit: &str) -> String {
    // A rate over a stage shorter than this says nothing.
    if secs >= 0.5 {
        format!("{} {unit}/s", si(done as f64 / secs))
    } else {
        String::new()
    }
}

impl Progress for Console {
    fn begin(&self, name: &str, total: u64, unit: &'static str) {
        self.end();
        self.pos.store(0, Ordering::Relaxed);
        let bar = match self.mode {
            Mode::Bars => {
                let b = self.multi.add(ProgressBar::new(total));
                b.set_style(
                    ProgressStyle::with_template(
                        "{prefix:>16} [{bar:30.cyan}] {done}/{all} {msg}  {rate}/s  ETA {eta}",
                    )
                    .unwrap()
                    .with_key("done", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}", si(s.pos() as f64));
                    })
                    .with_key("all", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}", si(s.len().unwrap_or(0) as f64));
                    })
                    .with_key("rate", |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{}", si(s.per_sec()));
                    })
                    .progress_chars("=> "),
                );
                b.set_prefix(name.to_string());
                b.set_message(unit);
                b.enable_steady_tick(Duration::from_millis(200));
                Some(b)
            }
            Mode::Plain => {
                *self.last_plain.lock().unwrap() = Instant::now();
                None
            }
            Mode::Quiet => None,
        };
        *self.stage.lock().unwrap() =
            Some(Stage { name: name.to_string(), total, unit, start: Instant::now(), bar });
    }

    fn advance(&self, n: u64) {
        let done = self.pos.fetch_add(n, Ordering::Relaxed) + n;
        match self.mode {
            Mode::Bars => {
                if let Some(s) = self.stage.lock().unwrap().as_ref() {
                    if let Some(b) = &s.bar {
                        b.set_position(done.min(s.total));
                    }
                }
            }
            Mode::Plain => {
                // At most one line per PLAIN_EVERY, from whichever thread gets there first.
                let Ok(mut last) = self.last_plain.try_lock() else { return };
                if last.elapsed() < PLAIN_EVERY {
                    return;
                }
                *last = Instant::now();
                drop(last);
                if let Some(s) = self.stage.lock().unwrap().as_ref() {
                    let secs = s.start.elapsed().as_secs_f64();
                    let frac = if s.total > 0 { done as f64 / s.total as f64 } else { 1.0 };
                    let eta = if frac > 0.0 { secs * (1.0 - frac) / frac } else { f64::NAN };
                    eprintln!(
                        "{:>16}: {:5.1}%  {}/{} {}  {}  ETA {eta:.0} s",
                        s.name,
                        100.0 * frac,
                        si(done as f64),
                        si(s.total as f64),
                        s.unit,
                        rate(done, secs, s.unit)
                    );
                }
            }
            Mode::Quiet => {}
        }
    }

    fn end(&self) {
        let Some(s) = self.stage.lock().unwrap().take() else { return };
        let secs = s.start.elapsed().as_secs_f64();
        let done = self.pos.load(Ordering::Relaxed).min(s.total);
        if let Some(b) = &s.bar {
            b.finish_and_clear();
            self.multi.remove(b);
        }
        self.line(format!(
            "{:>16}  {secs:8.2} s  {} {}  {}",
            s.name,
            si(done as f64),
            s.unit,
            rate(done, secs, s.unit)
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::si;

    #[test]
    fn si_prefixes() {
        assert_eq!(si(12.0), "12");
        assert_eq!(si(1234.0), "1.234k");
        assert_eq!(si(2_500_000.0), "2.5M");
        assert_eq!(si(0.5), "0.5");
    }
}
