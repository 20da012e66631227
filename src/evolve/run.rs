//! The run loop: a [`Search`] from its first generation (or a checkpoint) to
//! its answer, with the policies a whole run has: the re-tests of the
//! answer on held-out worlds for a target rate, the stop when every trial of
//! a generation faulted, when a checkpoint is due, and stopping at a request.
//!
//! It reports what happens as [`Event`]s to a callback and does no IO: the
//! caller draws progress, writes the statistics and saves checkpoints
//! (`fsac evolve`), or prints lines (`benches/research.rs`), or records
//! (the tests). Generic over [`Problem`], like the search.
//!
//! In a distributed run every rank runs the same loop (the stop request is
//! agreed on at each generation's barrier, and every rank re-tests, so all
//! decide alike); only the caller knows which rank writes.

use crate::evolve::evaluation::{evaluate, Evaluation};
use crate::evolve::genome::Genome;
use crate::evolve::problem::Problem;
use crate::evolve::search::{automaton, tag, RunResult, RunState, Search};
use crate::evolve::stats::GenerationStats;
use crate::rng;
use crate::settings::Settings;
use std::sync::atomic::{AtomicBool, Ordering};

/// Stop as soon as the run's answer reaches a success rate on held-out worlds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// The success rate to reach, in (0, 1].
    pub rate: f64,
    /// Re-test at every generation that is a multiple of this (whatever the
    /// generation the run started from, so a resumed run stops where the
    /// uninterrupted one did), and at the last.
    pub every: u64,
    /// Held-out worlds of each re-test.
    pub trials: u32,
    /// Their seed: trial `t` plays `stream(seed, [RETEST, t])`, never a
    /// stream the search trains on nor one `fsac eval` tests on (its worlds
    /// are `[TEST, t]`), so eval's figure for the answer is not the one it
    /// was stopped on.
    pub seed: u64,
}

/// The policies of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunConfig {
    pub target: Option<Target>,
    /// A checkpoint is due every this many generations (and at the end of
    /// the loop); `None`: never.
    pub checkpoint_every: Option<u64>,
}

/// The answer the run would give at some generation, and how it did on the
/// target's held-out worlds.
#[derive(Clone, Debug, PartialEq)]
pub struct Retest {
    pub generation: u64,
    pub result: RunResult,
    pub eval: Evaluation,
    /// At or above the target rate.
    pub reached: bool,
}

/// What the callback answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Continue,
    /// Stop after this generation (as a set stop flag does).
    Stop,
}

/// A generation was scored: what the callback sees of it, and the one thing
/// it may change before the next one.
pub struct Generation<'e, 'p, P: Problem> {
    pub stats: &'e GenerationStats,
    /// The latest re-test (of this generation or an earlier one), with a target.
    pub retest: Option<&'e Retest>,
    search: &'e mut Search<'p, P>,
}

impl<'p, P: Problem> Generation<'_, 'p, P> {
    pub fn search(&self) -> &Search<'p, P> {
        self.search
    }

    /// The settings of the generations to come (see [`Search::settings_mut`]).
    pub fn settings_mut(&mut self) -> &mut Settings {
        self.search.settings_mut()
    }
}

/// What the loop reports, in this order within a generation: its re-test
/// (if one is due), the generation, a checkpoint (if one is due).
pub enum Event<'e, 'p, P: Problem> {
    /// The answer was re-tested (with a target): also before the first
    /// generation of a run resumed at a re-test generation, and in
    /// [`Run::answer`] when the last re-test was of an earlier generation.
    Retest(&'e Retest),
    Generation(Generation<'e, 'p, P>),
    /// A checkpoint is due: the caller saves this state
    /// ([`crate::evolve::save_checkpoint`]) if it keeps checkpoints.
    Checkpoint(&'e RunState),
}

/// How the loop ended.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// All generations were run.
    Done,
    /// A re-test reached the target.
    Reached,
    /// A stop was asked for (the flag, on any rank, or the callback); also
    /// when the request came during the last generation.
    Stopped,
    /// Every trial of this generation ended in a fault: a fault scores
    /// nothing, so the search cannot learn. The loop ends at once, with no
    /// checkpoint of the generation.
    AllFaulted(GenerationStats),
}

/// A run's answer: what the run writes, and its last re-test with a target.
#[derive(Clone, Debug, PartialEq)]
pub struct Answer {
    pub result: RunResult,
    pub retest: Option<Retest>,
}

/// Re-test scores kept from one re-test for the next: the same trials give
/// the same scores, and consecutive generations share most candidates.
#[derive(Default)]
struct Memo {
    validated: Vec<(Genome, f64)>,
    /// The same per portfolio run (its answer alone).
    validated_of_run: Vec<Vec<(Genome, f64)>>,
    /// The held-out scores of the last re-test's answers.
    held_out: Vec<(Genome, Evaluation)>,
}

/// One run of a search: [`Run::run`] the loop, then [`Run::answer`].
pub struct Run<'p, P: Problem> {
    search: Search<'p, P>,
    config: RunConfig,
    memo: Memo,
    retested: Option<Retest>,
}

impl<'p, P: Problem> Run<'p, P> {
    /// A run of `search` (new, resumed, or one rank of a distributed run).
    pub fn new(search: Search<'p, P>, config: RunConfig) -> Self {
        Run {
            search,
            config,
            memo: Memo::default(),
            retested: None,
        }
    }

    pub fn search(&self) -> &Search<'p, P> {
        &self.search
    }

    /// Runs generations until all are done, the target is reached, a stop
    /// is asked for, or every trial of a generation faulted. `stop` is read
    /// before each generation (and once after the last), so a signal
    /// handler may set it at any time. An error of the callback ends the
    /// loop at once and is returned.
    ///
    /// A run stopped before generation 0 was scored scores it anyway, so
    /// that there is an answer.
    pub fn run<E>(
        &mut self,
        stop: &AtomicBool,
        mut on_event: impl FnMut(Event<'_, 'p, P>) -> Result<Control, E>,
    ) -> Result<End, E> {
        let mut asked = false;
        let state = self.search.state();
        if !state.population.is_empty() && state.generation > 0 && self.retest_due(state.generation)
        {
            // Resumed at a re-test generation: the uninterrupted run re-tested here too.
            asked |= self.retest_now(&mut on_event)? == Control::Stop;
        }
        let mut halted = false;
        while !self.search.is_done() && !self.reached() {
            // Every rank stops at the same generation when any of them is asked to.
            if self.search.any_rank(asked || stop.load(Ordering::SeqCst)) {
                halted = true;
                break;
            }
            let stats = self.search.step();
            if self.retest_due(stats.generation) || self.search.is_done() {
                asked |= self.retest_now(&mut on_event)? == Control::Stop;
            }
            asked |= self.generation(&stats, &mut on_event)? == Control::Stop;
            if stats.trials > 0 && stats.faults == stats.trials {
                return Ok(End::AllFaulted(stats));
            }
            let due = self.config.checkpoint_every.is_some_and(|every| {
                stats.generation.is_multiple_of(every.max(1))
                    || self.search.is_done()
                    || self.reached()
            });
            if due {
                asked |= on_event(Event::Checkpoint(self.search.state()))? == Control::Stop;
            }
        }
        let stopped = halted || asked || stop.load(Ordering::SeqCst);
        if self.search.state().population.is_empty() {
            let stats = self.search.step();
            self.generation(&stats, &mut on_event)?;
        }
        if stopped && self.config.checkpoint_every.is_some() {
            on_event(Event::Checkpoint(self.search.state()))?;
        }
        Ok(if self.reached() {
            End::Reached
        } else if stopped {
            End::Stopped
        } else {
            End::Done
        })
    }

    /// The run's answer once [`Run::run`] has ended: with a target, that of
    /// a re-test of the current generation (made now, and reported, if the
    /// last one was of an earlier generation: a stop, a resumed run at its
    /// end); without one, [`Search::finish`]. `None` before generation 0.
    pub fn answer<E>(
        &mut self,
        mut on_event: impl FnMut(Event<'_, 'p, P>) -> Result<Control, E>,
    ) -> Result<Option<Answer>, E> {
        let generation = self.search.state().generation;
        let last = self.retested.as_ref().map(|r| r.generation);
        if self.config.target.is_some() && last != Some(generation) {
            self.retest_now(&mut on_event)?;
        }
        let result = match &self.retested {
            Some(r) => Some(r.result.clone()),
            None => self.search.finish(),
        };
        Ok(result.map(|result| Answer {
            result,
            retest: self.retested.clone(),
        }))
    }

    fn reached(&self) -> bool {
        self.retested.as_ref().is_some_and(|r| r.reached)
    }

    fn retest_due(&self, generation: u64) -> bool {
        self.config
            .target
            .is_some_and(|t| generation > 0 && generation.is_multiple_of(t.every.max(1)))
    }

    fn generation<E>(
        &mut self,
        stats: &GenerationStats,
        on_event: &mut impl FnMut(Event<'_, 'p, P>) -> Result<Control, E>,
    ) -> Result<Control, E> {
        on_event(Event::Generation(Generation {
            stats,
            retest: self.retested.as_ref(),
            search: &mut self.search,
        }))
    }

    /// Re-tests the current answer (with a target), keeps it as the latest
    /// and reports it.
    fn retest_now<E>(
        &mut self,
        on_event: &mut impl FnMut(Event<'_, 'p, P>) -> Result<Control, E>,
    ) -> Result<Control, E> {
        let Some(target) = self.config.target else {
            return Ok(Control::Continue);
        };
        let generation = self.search.state().generation;
        let mut seen: Vec<(Genome, Evaluation)> = Vec::new();
        let mut chosen = None;
        if self.search.settings().runs > 1 {
            // A portfolio stops at the first run whose own answer passes.
            for k in self.search.alive_runs() {
                if self.memo.validated_of_run.len() <= k {
                    self.memo.validated_of_run.resize(k + 1, Vec::new());
                }
                let memo = &mut self.memo.validated_of_run[k];
                let Some(result) = self.search.finish_runs(&[k], memo) else {
                    continue;
                };
                let eval = self.held_out(&target, &result.best, &mut seen);
                if reaches(&target, &eval) {
                    chosen = Some((result, eval));
                    break;
                }
            }
        }
        let (result, eval) = match chosen {
            Some(c) => c,
            None => {
                let Some(result) = self.search.finish_with(&mut self.memo.validated) else {
                    return Ok(Control::Continue);
                };
                let eval = self.held_out(&target, &result.best, &mut seen);
                (result, eval)
            }
        };
        self.memo.held_out = seen;
        let retest = Retest {
            generation,
            result,
            reached: reaches(&target, &eval),
            eval,
        };
        on_event(Event::Retest(self.retested.insert(retest)))
    }

    /// The held-out re-test of `genome` (from the last re-test's or this
    /// one's, when it was already scored), noted in `seen`.
    fn held_out(
        &self,
        target: &Target,
        genome: &Genome,
        seen: &mut Vec<(Genome, Evaluation)>,
    ) -> Evaluation {
        let known = seen.iter().chain(&self.memo.held_out);
        if let Some((_, eval)) = known.into_iter().find(|(g, _)| g == genome) {
            let eval = eval.clone();
            seen.push((genome.clone(), eval.clone()));
            return eval;
        }
        let problem = self.search.problem();
        let fsa = automaton(problem, genome, "candidate");
        let eval = evaluate(problem, &problem.prepare(&fsa), target.trials.into(), |t| {
            rng::stream(target.seed, &[tag::RETEST, t])
        });
        seen.push((genome.clone(), eval.clone()));
        eval
    }
}

/// At or above the target rate, counted in trials, so that 93% of 5,000 is
/// 4,650 exactly.
fn reaches(target: &Target, eval: &Evaluation) -> bool {
    eval.successes as f64 >= target.rate * eval.trials as f64 - 1e-9
}

/// Runs a whole search with no target and no checkpoints: the answer and
/// the final state; `progress` sees each generation's statistics.
pub fn evolve<P: Problem>(
    problem: &P,
    settings: Settings,
    stop: &AtomicBool,
    mut progress: impl FnMut(&GenerationStats),
) -> Result<(RunResult, RunState), String> {
    let mut run = Run::new(Search::new(problem, settings)?, RunConfig::default());
    let mut on_event = |event: Event<'_, '_, P>| {
        if let Event::Generation(g) = event {
            progress(g.stats);
        }
        Ok::<_, String>(Control::Continue)
    };
    run.run(stop, &mut on_event)?;
    let answer = run.answer(&mut on_event)?;
    let answer = answer.ok_or("the search produced no individual")?;
    Ok((answer.result, run.search.state().clone()))
}
