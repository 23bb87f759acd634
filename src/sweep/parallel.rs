//! The runs of a grid on `jobs` threads (`std::thread::scope`): each thread takes the next
//! run not yet started, and the results are put back in grid order, so the output does not
//! depend on the number of jobs nor on which run finishes first. The calling thread reports
//! progress after every finished run.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use super::grid::{Grid, RunSpec};
use super::run::{RunMetrics, run_one};

/// A run of the grid and its figures, or why it could not start.
pub type RunOutcome = (RunSpec, Result<RunMetrics, String>);

/// How far a sweep is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Runs finished.
    pub done: usize,
    /// Runs in the grid.
    pub total: usize,
    /// Wall time since the start.
    pub elapsed: Duration,
}

impl Progress {
    /// The time left if the remaining runs take as long as the finished ones on average
    /// (`None` before the first one finished).
    pub fn eta(&self) -> Option<Duration> {
        (self.done > 0).then(|| {
            self.elapsed
                .mul_f64((self.total - self.done) as f64 / self.done as f64)
        })
    }
}

/// The outcome of each run of `grid`, in grid order ([`Grid::runs`]), on `jobs` threads (at
/// least one); `progress` is called on the calling thread after every finished run.
pub fn run_grid(grid: &Grid, jobs: usize, progress: &mut dyn FnMut(Progress)) -> Vec<RunOutcome> {
    let runs = grid.runs();
    let total = runs.len();
    let next = AtomicUsize::new(0);
    let started = Instant::now();
    let mut results: Vec<Option<Result<RunMetrics, String>>> = vec![None; total];
    std::thread::scope(|scope| {
        let (sender, receiver) = mpsc::channel();
        for _ in 0..jobs.clamp(1, total.max(1)) {
            let sender = sender.clone();
            let (next, runs) = (&next, &runs);
            scope.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(run) = runs.get(i) else { break };
                    if sender.send((i, run_one(grid, run))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        for (done, (i, outcome)) in receiver.iter().enumerate() {
            results[i] = Some(outcome);
            progress(Progress {
                done: done + 1,
                total,
                elapsed: started.elapsed(),
            });
        }
    });
    runs.into_iter()
        .zip(results)
        .map(|(run, outcome)| {
            (
                run,
                outcome.unwrap_or_else(|| Err("the run's thread stopped".into())),
            )
        })
        .collect()
}

/// The number of jobs by default: the cores this process may use.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
