//! Progress reporting: the bake names each stage and its total before the stage starts, then
//! reports the units done, so a front end can show a bar with a rate and an ETA per stage.
//!
//! A stage is one of `load`, `unwrap`, `bvh`, `texels`, `plan`, `solve` (per page; with
//! `--target-error` the pilot and each adaptive round), `probe`, `bounce k` (radiosity),
//! `vertices`, `denoise`, `dilate`, `seams`, `dedup` and `write`. Totals are exact: a stage
//! that does not know its work before it starts splits into stages that do (an adaptive round
//! knows its samples once the allocation is made).
//!
//! **A stage's units never exceed its total**, and `begin` ends the stage before it.

/// Receives the bake's progress. Methods are called from worker threads (`advance`) and from
/// the driving thread (`begin`, `end`).
pub trait Progress: Sync {
    /// A stage starts: `total` units of `unit` ("rows", "samples", "pages", ...).
    fn begin(&self, stage: &str, total: u64, unit: &'static str);
    /// `n` more units of the current stage are done.
    fn advance(&self, n: u64);
    /// The current stage is done.
    fn end(&self);
}

/// Reports nothing (tests, benchmarks, library callers that do not show progress).
pub struct NoProgress;

impl Progress for NoProgress {
    fn begin(&self, _: &str, _: u64, _: &'static str) {}
    fn advance(&self, _: u64) {}
    fn end(&self) {}
}

/// Runs `f` as one stage of `total` units that reports them all when it returns (also on
/// error): for stages too short or too coarse to report finer.
pub fn stage<T>(
    p: &dyn Progress,
    name: &str,
    total: u64,
    unit: &'static str,
    f: impl FnOnce() -> T,
) -> T {
    p.begin(name, total, unit);
    let r = f();
    p.advance(total);
    p.end();
    r
}

/// Records every stage as `(name, total, unit, done)`, in order: for tests, and for callers
/// that want the stages after the fact.
#[derive(Default)]
pub struct Recorder(pub std::sync::Mutex<Vec<(String, u64, &'static str, u64)>>);

impl Progress for Recorder {
    fn begin(&self, stage: &str, total: u64, unit: &'static str) {
        self.0.lock().unwrap().push((stage.to_string(), total, unit, 0));
    }
    fn advance(&self, n: u64) {
        if let Some(s) = self.0.lock().unwrap().last_mut() {
            s.3 += n;
        }
    }
    fn end(&self) {}
}
