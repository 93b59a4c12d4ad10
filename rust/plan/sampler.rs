//! What the sampling planners (PI² and the elite search) share: a checked
//! configuration, a pool of worker threads, the last plan's report (which is PI²'s warm
//! start), and a plan that executes the first sweep of the optimised horizon. Each
//! planner is a [`Search`]: its configuration and how one plan is found.

use std::fmt::Debug;

use super::pool;
use super::{Planner, Sweep};
use crate::error::Result;
use crate::sim::Simulator;

/// What the last plan did, to draw the paper's Fig. 4.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanReport {
    /// The optimised horizon (the cheapest plan seen); its first sweep is executed.
    pub horizon: Vec<Sweep>,
    /// Iterations run.
    pub iterations: usize,
    /// The cost each iteration started from (PI²: the noiseless cost Q(θ); the elite
    /// search: the best cost so far).
    pub costs: Vec<f64>,
    /// The cost of the returned horizon: the cheapest plan evaluated, never above any
    /// entry of `costs`.
    pub best_cost: f64,
}

/// The plan a [`Search`] made last in this episode, and the simulator's sweep count
/// when it made it.
pub type Previous = (u64, PlanReport);

/// A sampling planner's configuration and search: what differs between PI² and the
/// elite search. [`Sampler`] does the rest.
pub trait Search: Clone + Debug + PartialEq + Send + Sync {
    /// Checks every setting; a [`Sampler`] is only made from a valid configuration.
    fn validate(&self) -> Result<()>;

    /// The planner name users type for this configuration.
    fn name(&self) -> String;

    /// One plan for `sim`'s state, on `pool`: the optimised horizon (at least one
    /// sweep, in the work area) and its cost history. `previous` is this episode's
    /// last plan. `stop` is asked between iterations; when it says yes, the search
    /// ends and returns `None`.
    fn search(
        &self,
        pool: &rayon::ThreadPool,
        sim: &Simulator,
        previous: Option<&Previous>,
        stop: &mut dyn FnMut() -> bool,
    ) -> Option<PlanReport>;

    /// See [`Planner::finished`].
    fn finished(&self, _sim: &Simulator) -> bool {
        false
    }
}

/// A sampling planner: configuration `C`, its thread pool and the last plan.
pub struct Sampler<C: Search> {
    config: C,
    pool: rayon::ThreadPool,
    last: Option<Previous>,
}

impl<C: Search> Sampler<C> {
    /// `threads` in 1..=[`pool::MAX_THREADS`] rayon workers; results do not depend on it.
    pub fn new(config: C, threads: usize) -> Result<Self> {
        config.validate()?;
        let pool = pool::pool(threads)?;
        Ok(Self {
            config,
            pool,
            last: None,
        })
    }

    pub fn config(&self) -> &C {
        &self.config
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    #[cfg(test)]
    pub(super) fn pool(&self) -> &rayon::ThreadPool {
        &self.pool
    }

    pub fn report(&self) -> Option<&PlanReport> {
        self.last.as_ref().map(|(_, r)| r)
    }

    /// Forgets the last plan (a new episode).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// The next sweep for `sim`'s state: the first of the optimised horizon, at least
    /// a cell long. `stop` is asked between iterations; when it says yes, planning ends,
    /// `None` is returned and the planner is as it was.
    pub fn plan_with(&mut self, sim: &Simulator, stop: &mut dyn FnMut() -> bool) -> Option<Sweep> {
        let report = self.config.search(&self.pool, sim, self.last.as_ref(), stop)?;
        let first = report.horizon[0].at_least(sim.map().resolution(), sim.work_area());
        self.last = Some((sim.sweep_count(), report));
        Some(first)
    }

    /// [`Sampler::plan_with`] without interruption.
    pub fn plan(&mut self, sim: &Simulator) -> Sweep {
        self.plan_with(sim, &mut || false).expect("never stopped")
    }
}

impl<C: Search> Planner for Sampler<C> {
    fn name(&self) -> String {
        self.config.name()
    }

    fn plan_with(&mut self, sim: &Simulator, stop: &mut dyn FnMut() -> bool) -> Option<Sweep> {
        Sampler::plan_with(self, sim, stop)
    }

    fn reset(&mut self) {
        Sampler::reset(self);
    }

    fn report(&self) -> Option<&PlanReport> {
        Sampler::report(self)
    }

    fn threads(&self) -> usize {
        Sampler::threads(self)
    }

    fn finished(&self, sim: &Simulator) -> bool {
        self.config.finished(sim)
    }
}
