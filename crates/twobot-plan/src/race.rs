//! The cuts of hopeless candidates (the coarse phase's and the fine phase's), made independent
//! of the thread schedule.
//!
//! Each candidate runs on its own thread ([`Race::run`]). A candidate is abandoned once another has
//! converged to a clearly better coarse solution (see [`Race::hopeless`]); which others
//! count is decided by their iteration counts, not by which finished first in wall time: a
//! candidate at its `it`-th iteration counts exactly those that converged within `it`
//! iterations, and waits, when the cut could apply to it, until every other candidate has
//! either finished or reached that iteration too. The outcome of `plan()` is then a function
//! of the scenario and the options only, on any number of cores (reading the best converged
//! t_f as it stands in wall time would make it depend on the thread schedule).
//!
//! No deadlock: a candidate waits only for candidates at a lower iteration, so the one
//! furthest behind never waits; each has its own OS thread, so a waiting one never keeps
//! another from running.

use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

/// Where each candidate stands.
#[derive(Clone, Copy, Debug, Default)]
struct Runner {
    /// The iteration it has reached.
    progress: usize,
    /// Once finished: its iterations and its score (its t_f if it converged and is feasible
    /// to 1e-3, else +∞).
    finished: Option<(usize, f64)>,
}

/// The shared progress of the coarse phase's candidates.
pub(crate) struct Race {
    runners: Mutex<Vec<Runner>>,
    changed: Condvar,
}

impl Race {
    /// A race of `n` candidates, none started.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            runners: Mutex::new(vec![Runner::default(); n]),
            changed: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Vec<Runner>> {
        // A poisoned lock means a candidate panicked; its entry is still consistent.
        self.runners.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Whether candidate `c`, at the start of iteration `it` with coarse t_f `t` and largest
    /// violation `violation`, is abandoned: when a candidate that converged within `it`
    /// iterations is better, and `c` is still 25 % slower after 8 iterations from a point
    /// within 1 cm of feasible, or still violates a constraint by more than 1 mm after 15 and is
    /// already slower.
    pub(crate) fn hopeless(&self, c: usize, t: f64, it: usize, violation: f64) -> bool {
        let could = it >= 8 && (violation < 1e-2 || (violation > 1e-3 && it >= 15));
        self.cut(c, it, could, |best| {
            (violation < 1e-2 && t > 1.25 * best) || (violation > 1e-3 && it >= 15 && t > best)
        })
    }

    /// Candidate `c` reached iteration `it`; when `could` (the cut can apply to it at all),
    /// waits until every other candidate has finished or reached `it` too and answers `rule`
    /// of the best score among those that finished within `it` iterations (never when there is
    /// none).
    pub(crate) fn cut(
        &self,
        c: usize,
        it: usize,
        could: bool,
        rule: impl FnOnce(f64) -> bool,
    ) -> bool {
        let mut runners = self.lock();
        runners[c].progress = it;
        self.changed.notify_all();
        if !could {
            return false;
        }
        let runners = self
            .changed
            .wait_while(runners, |r| {
                r.iter()
                    .enumerate()
                    .any(|(d, x)| d != c && x.finished.is_none() && x.progress < it)
            })
            .unwrap_or_else(PoisonError::into_inner);
        let best = runners
            .iter()
            .filter_map(|x| x.finished)
            .filter(|&(iterations, _)| iterations <= it)
            .map(|(_, score)| score)
            .fold(f64::INFINITY, f64::min);
        best.is_finite() && rule(best)
    }

    /// Marks candidate `c` finished after `iterations` with `score` (+∞ unless it converged).
    pub(crate) fn finish(&self, c: usize, iterations: usize, score: f64) {
        self.lock()[c].finished = Some((iterations, score));
        self.changed.notify_all();
    }

    /// Runs `solve(c, race)` for every candidate `c` in `0..n`, each on its own thread, and
    /// returns the results in candidate order. A candidate that panics is marked finished
    /// without a score (so that none waits for it) and the panic is resumed here.
    pub(crate) fn run<T: Send>(n: usize, solve: impl Fn(usize, &Race) -> T + Sync) -> Vec<T> {
        let race = Race::new(n);
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..n)
                .map(|c| {
                    let (race, solve) = (&race, &solve);
                    scope.spawn(move || {
                        let _finished = FinishGuard { race, c };
                        solve(c, race)
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        })
    }
}

/// Marks its candidate finished without a score unless [`Race::finish`] did (see
/// [`Race::run`]).
struct FinishGuard<'a> {
    race: &'a Race,
    c: usize,
}

impl Drop for FinishGuard<'_> {
    fn drop(&mut self) {
        let mut runners = self.race.lock();
        if runners[self.c].finished.is_none() {
            runners[self.c].finished = Some((usize::MAX, f64::INFINITY));
        }
        drop(runners);
        self.race.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_candidate_counts_only_those_converged_within_its_iterations() {
        let race = Race::new(2);
        // Candidate 1 converged to 4.0 s after 10 iterations.
        race.finish(1, 10, 4.0);
        // Candidate 0 at its 8th iteration, 5.5 s (> 1.25 × 4.0), nearly feasible: candidate 1
        // had not converged yet at that iteration count, so nothing cuts it.
        assert!(!race.hopeless(0, 5.5, 8, 1e-4));
        // At its 10th iteration it does.
        assert!(race.hopeless(0, 5.5, 10, 1e-4));
        // Within 25 %: kept.
        assert!(!race.hopeless(0, 4.9, 10, 1e-4));
        // Infeasible by more than 1 mm: cut after 15 when slower at all, not before.
        assert!(!race.hopeless(0, 4.1, 14, 5e-2));
        assert!(race.hopeless(0, 4.1, 15, 5e-2));
    }

    #[test]
    fn a_candidate_waits_for_one_behind_it() {
        let race = Race::new(2);
        std::thread::scope(|scope| {
            let ahead = scope.spawn(|| race.hopeless(0, 6.0, 9, 1e-4));
            // Candidate 1 reaches iteration 5, then converges after 7 iterations at 4.0 s:
            // candidate 0, at its 9th, must see it.
            assert!(!race.hopeless(1, 4.2, 5, 1e-3));
            race.finish(1, 7, 4.0);
            assert!(ahead.join().unwrap_or(false));
        });
    }
}
