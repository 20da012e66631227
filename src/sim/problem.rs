//! `Simulation`: a checked program as the search's `Problem`, and the one
//! way every command runs automata on it (`evolve`, `eval`, `run`, benches).
//!
//! An `evolve` item names the skills the search may use; their signatures
//! (`Problem::skills`, in that order) carry their `SkillId`s, so the
//! automata the search hands to `prepare` name skills by table row like any
//! other. `Ending::Exit(i)` indexes the automaton's own exits; for the
//! search's automata those are `Problem::exits()`: the union of the chosen
//! skills' exit outcomes, in first-seen order.

use super::bind::{PreparedFsa, RunOptions};
use super::engine::Executable;
use super::lockstep::{self, LockstepScratch};
use super::monitor::{MonitorTally, Monitors, Watch};
use super::runtime::{Fault, Scratch};
use super::trace::Trace;
use super::trial::{self, At, DrawnWorld, Observer, TrialResult};
use crate::check::ir::{OutcomeId, Program, RewardRole};
use crate::check::{CheckedEvolve, CheckedProperty, PropertyGuard};
use crate::diag::{Code, Diagnostic};
use crate::evolve::{evaluate, tag, Evaluation, MetricInfo, Problem, TrialOutcome, MAX_METRICS};

// The checker bounds the metrics of a program by the number a trial holds.
const _: () = assert!(crate::check::ir::MAX_METRICS == MAX_METRICS);
use crate::fsa::{Fsa, SkillId, SkillSig};
use crate::props::Verdict;
use crate::rng::{self, Rng};
use std::cell::RefCell;
use std::sync::Arc;

thread_local! {
    // One scratch per worker thread: trials allocate nothing once it is warm.
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::new());
    static LOCKSTEP: RefCell<(LockstepScratch, Vec<Option<TrialResult>>)> =
        RefCell::new(Default::default());
}

/// Runs `f` on this thread's scratch, or on a fresh one if a trial
/// re-entered it (only then).
fn with_scratch<T>(f: impl FnOnce(&mut Scratch) -> T) -> T {
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut scratch) => f(&mut scratch),
        Err(_) => f(&mut Scratch::new()),
    })
}

/// A program ready to run, a skill subset, a reward and a transition limit.
#[derive(Clone, Debug)]
pub struct Simulation {
    exe: Arc<Executable>,
    sigs: Vec<SkillSig>,
    exits: Vec<String>,
    options: RunOptions,
    /// The program's metrics, in the order trials hold them.
    metrics: Vec<MetricInfo>,
    /// The exits that count as success (empty: the exit named `success`).
    success: Vec<String>,
    /// The reward is a `cost`.
    cost: bool,
    /// The properties every automaton the search keeps must satisfy.
    guard: Option<Arc<PropertyGuard>>,
}

impl Simulation {
    /// `skills`: the table rows the search may use (its `Problem::skills`,
    /// in this order); `reward`: index into `program.rewards`, or `None` for
    /// 1.0 on the exit `success` and 0.0 otherwise; `limit`: the transition
    /// limit L. The program is made executable here, once ([`Executable::new`]).
    pub fn new(
        program: Program,
        skills: &[SkillId],
        reward: Option<usize>,
        limit: u32,
    ) -> Result<Simulation, Diagnostic> {
        Simulation::on(Executable::new(program), skills, reward, limit)
    }

    /// The same simulation over an executable already built (for example one
    /// walking the tree, in the tests and the engine bench).
    pub fn on(
        exe: Executable,
        skills: &[SkillId],
        reward: Option<usize>,
        limit: u32,
    ) -> Result<Simulation, Diagnostic> {
        let program = exe.program();
        let mut sigs = Vec::with_capacity(skills.len());
        let mut exits: Vec<String> = Vec::new();
        for &id in skills {
            let sig = signature(program, id)?;
            for e in &sig.exits {
                if !exits.contains(e) {
                    exits.push(e.clone());
                }
            }
            sigs.push(sig);
        }
        if let Some(r) = reward {
            if r >= program.rewards.len() {
                return Err(internal(format!("reward index {r} out of range")));
            }
        }
        let metrics = program
            .rewards
            .iter()
            .filter(|r| r.role.is_metric())
            .take(MAX_METRICS)
            .map(|r| MetricInfo {
                name: r.name.clone(),
                rate: r.role == RewardRole::Rate,
            })
            .collect();
        let cost = reward
            .and_then(|r| program.rewards.get(r))
            .is_some_and(|r| r.role == RewardRole::Cost);
        Ok(Simulation {
            exe: Arc::new(exe),
            sigs,
            exits,
            options: RunOptions { limit, reward },
            metrics,
            success: Vec::new(),
            cost,
            guard: None,
        })
    }

    /// The same simulation with the exits named `success` counting as
    /// success (an automaton's `success` line, a search's setting; empty:
    /// the exit named `success`).
    pub fn with_success(mut self, success: &[String]) -> Simulation {
        self.success = success.to_vec();
        self
    }

    /// The same simulation, whose search keeps only automata that satisfy
    /// `properties` (an `evolve` item's `satisfies`): `Problem::admissible`
    /// proves each on the bred automaton, with this simulation's limit.
    pub fn with_properties(mut self, properties: &[CheckedProperty]) -> Simulation {
        // The proofs bound traces by this simulation's own limit.
        let RunOptions {
            limit: transitions, ..
        } = self.options;
        // A monitored property (a world atom) cannot be screened: with only
        // those, the search has nothing to prove (`Problem::screens`).
        let screened = properties.iter().any(|p| !p.property.is_monitored());
        self.guard = screened.then(|| {
            Arc::new(PropertyGuard::new(
                self.exe.program(),
                properties,
                transitions,
            ))
        });
        self
    }

    /// The first property `fsa` violates, with the verdict (a refutation
    /// with its counterexample, or a proof too large to finish, which the
    /// search counts as a violation); `None` when it satisfies them all.
    pub fn violation(&self, fsa: &Fsa) -> Option<(&CheckedProperty, Verdict)> {
        self.guard.as_ref()?.violation(fsa)
    }

    /// The properties the search enforces.
    pub fn properties(&self) -> &[CheckedProperty] {
        self.guard.as_ref().map_or(&[], |g| g.properties())
    }

    /// The simulation an `evolve` item describes: its skills, its reward and
    /// its `max_transitions` setting.
    pub fn from_evolve(program: Program, item: &CheckedEvolve) -> Result<Simulation, Diagnostic> {
        Simulation::new(
            program,
            &item.skills,
            item.reward,
            item.settings.max_transitions,
        )
        .map(|s| {
            s.with_success(&item.success)
                .with_properties(&item.properties)
        })
    }

    /// Refuses a search whose first generation holds no automaton that
    /// satisfies the properties: the diagnostic of the first automaton's
    /// first violation, at the `evolve` item (`Problem::admissible`).
    pub fn check_first_generation(
        &self,
        settings: &crate::settings::Settings,
        item: &CheckedEvolve,
    ) -> Result<(), Diagnostic> {
        let Err(fsa) = crate::evolve::search::first_generation_admissible(self, settings) else {
            return Ok(());
        };
        let Some((p, verdict)) = self.violation(&fsa) else {
            return Ok(());
        };
        let at = item
            .satisfies
            .iter()
            .find(|n| n.name == p.name)
            .map_or(item.span, |n| n.span);
        let d = crate::check::props_diagnostic(&fsa.name, p, &verdict, at);
        Err(d
            .unwrap_or_else(|| Diagnostic::new(Code::PropertyRefuted, "no automaton of the first generation satisfies the properties"))
            .with_note(format!(
                "no automaton of the first generation satisfies `{}` (each drawn up to {} times): the search has nothing to start from",
                p.name,
                crate::evolve::search::REDRAWS
            )))
    }

    pub fn program(&self) -> &Program {
        self.exe.program()
    }

    pub fn executable(&self) -> &Executable {
        &self.exe
    }

    pub fn options(&self) -> RunOptions {
        self.options
    }

    /// One trial with its fault, for reports (`trial` drops the fault).
    pub fn trial_result(&self, prepared: &PreparedFsa, rng: &mut Rng) -> TrialResult {
        with_scratch(|scratch| trial::run(&self.exe, prepared, rng, scratch, None, &mut ()))
    }

    /// One trial on each stream, run in lockstep (`sim::lockstep`), with
    /// their faults: the results `trial_result` gives on the same streams,
    /// each stream left where it leaves it.
    pub fn trial_results(&self, prepared: &PreparedFsa, rngs: &mut [Rng]) -> Vec<TrialResult> {
        let mut results = Vec::with_capacity(rngs.len());
        self.lockstep(prepared, None, rngs, |r| results.push(r));
        results
    }

    /// The same for trials whose worlds were drawn beforehand (`starts[t]`
    /// by [`Problem::start`] from the stream `rngs[t]` is now at).
    pub fn trial_results_from(
        &self,
        prepared: &PreparedFsa,
        starts: &[DrawnWorld],
        rngs: &mut [Rng],
    ) -> Vec<TrialResult> {
        let mut results = Vec::with_capacity(rngs.len());
        self.lockstep(prepared, Some(starts), rngs, |r| results.push(r));
        results
    }

    /// Runs one trial on each stream in lockstep, on this thread's buffers,
    /// and hands the results to `each` in trial order.
    fn lockstep(
        &self,
        prepared: &PreparedFsa,
        starts: Option<&[DrawnWorld]>,
        rngs: &mut [Rng],
        mut each: impl FnMut(TrialResult),
    ) {
        let mut run = |ls: &mut LockstepScratch, results: &mut Vec<Option<TrialResult>>| {
            results.clear();
            results.resize(rngs.len(), None);
            lockstep::run(&self.exe, prepared, starts, rngs, results, ls);
            for r in results.iter_mut() {
                each(r.take().unwrap_or_else(missing_result));
            }
        };
        LOCKSTEP.with(|cell| match cell.try_borrow_mut() {
            Ok(mut ls) => {
                let (scratch, results) = &mut *ls;
                run(scratch, results)
            }
            // Only if a trial re-entered this thread's buffers: fresh ones.
            Err(_) => run(&mut LockstepScratch::default(), &mut Vec::new()),
        });
    }

    /// One trial recorded step by step (`fsac run`).
    pub fn trace(&self, prepared: &PreparedFsa, rng: &mut Rng, trace: &mut Trace) -> TrialResult {
        prepared.run_trial(&self.exe, rng, &mut Scratch::new(), Some(trace))
    }

    /// [`Simulation::trace`] with the outcomes of the first steps dictated
    /// (`fsac run --outcomes`; `sim::forced`).
    pub fn trace_forced(
        &self,
        prepared: &PreparedFsa,
        rng: &mut Rng,
        trace: &mut Trace,
        forced: &[Option<OutcomeId>],
    ) -> Result<TrialResult, super::NotDeclared> {
        let mut tracer = super::Tracer::new(self.exe.program());
        let result = super::forced::run(
            &self.exe,
            prepared,
            rng,
            &mut Scratch::new(),
            forced,
            &mut tracer,
        )?;
        *trace = tracer.trace;
        Ok(result)
    }

    /// The held-out test stream of trial `t` for `seed` (`fsac eval`, `fsac
    /// run`, research): never one the search trains on.
    pub fn test_stream(seed: u64, t: u64) -> Rng {
        rng::stream(seed, &[tag::TEST, t])
    }

    /// Runs `trials` held-out trials of `fsa` in parallel (trial `t` on
    /// [`Simulation::test_stream`]).
    pub fn evaluate(&self, fsa: &Fsa, trials: u64, seed: u64) -> Evaluation {
        evaluate(self, &self.prepare(fsa), trials, |t| {
            Simulation::test_stream(seed, t)
        })
    }

    /// Draws `trials` worlds (trial `t` on [`Simulation::test_stream`]) and
    /// scores the reward on each as if the trial timed out at once: when
    /// every one of them faults, no automaton can score anything, and the
    /// fault says why (a `reject if` that always holds, a reward that is
    /// never finite). `None` when any of them runs.
    pub fn world_and_reward_fault(&self, trials: u64, seed: u64) -> Option<Fault> {
        let mut scratch = Scratch::new();
        let mut first = None;
        for t in 0..trials {
            let mut rng = Simulation::test_stream(seed, t);
            match trial::score_at_once(&self.exe, self.options.reward, &mut scratch, &mut rng) {
                Ok(()) => return None,
                Err(f) => {
                    first.get_or_insert(f);
                }
            }
        }
        first
    }

    /// Runs the held-out trials of [`Simulation::evaluate`] again, traced,
    /// and counts the visits of `fsa`'s own states (not those of automata
    /// it runs as skills) and the edges they take. Integer sums: the same
    /// for any thread count.
    pub fn usage(&self, fsa: &Fsa, trials: u64, seed: u64) -> Usage {
        use rayon::prelude::*;
        let prepared = self.prepare(fsa);
        let program = self.exe.program();
        (0..trials)
            .into_par_iter()
            .fold(
                || Usage::zero(fsa),
                |mut u, t| {
                    let mut counter = Counter {
                        program,
                        usage: &mut u,
                    };
                    with_scratch(|scratch| {
                        let mut rng = Simulation::test_stream(seed, t);
                        trial::run(&self.exe, &prepared, &mut rng, scratch, None, &mut counter)
                    });
                    u.trials += 1;
                    u
                },
            )
            .reduce(|| Usage::zero(fsa), Usage::add)
    }

    /// Runs the held-out trials of [`Simulation::evaluate`] again, each
    /// watched by `monitors` (`sim::monitor`): per monitored property, the
    /// trials that did not fault and those that violated it. Integer sums:
    /// the same for any thread count. Nothing runs without monitors.
    pub fn monitor(&self, fsa: &Fsa, monitors: &Monitors, trials: u64, seed: u64) -> MonitorTally {
        use rayon::prelude::*;
        if monitors.is_empty() {
            return MonitorTally::zero(monitors);
        }
        let prepared = self.prepare(fsa);
        (0..trials)
            .into_par_iter()
            .fold(
                || MonitorTally::zero(monitors),
                |mut tally, t| {
                    let mut watch = Watch::new(&self.exe, monitors, &mut tally);
                    with_scratch(|scratch| {
                        let mut rng = Simulation::test_stream(seed, t);
                        trial::run(&self.exe, &prepared, &mut rng, scratch, None, &mut watch)
                    });
                    tally
                },
            )
            .reduce(|| MonitorTally::zero(monitors), MonitorTally::merge)
    }

    /// The fault of the first faulting trial of an evaluation of `fsa` made
    /// by [`Simulation::evaluate`] (that trial, run again).
    pub fn first_fault(&self, fsa: &Fsa, ev: &Evaluation, seed: u64) -> Option<Fault> {
        let t = ev.first_fault_trial?;
        self.trial_result(&self.prepare(fsa), &mut Simulation::test_stream(seed, t))
            .fault
    }
}

/// How trials used an automaton: visits per state and, per state, how often
/// each wired outcome was followed (`fsac eval --states`).
#[derive(Clone, Debug, PartialEq, Eq, Default, serde::Serialize)]
pub struct Usage {
    pub trials: u64,
    /// By index into `Fsa::states`: skill executions of that state.
    pub visits: Vec<u64>,
    /// `edges[s][k]`: times state `s` ended with its skill's k-th wired outcome.
    pub edges: Vec<Vec<u64>>,
}

/// The observer behind [`Usage`]: counts the finished steps of the trial's
/// own states (a state whose nested run ended the trial never finished).
struct Counter<'u> {
    program: &'u Program,
    usage: &'u mut Usage,
}

impl Observer for Counter<'_> {
    fn left(&mut self, at: &At<'_>, outcome: Option<OutcomeId>, _scratch: &Scratch) {
        if at.depth != 0 {
            return;
        }
        if let Some(v) = self.usage.visits.get_mut(at.state) {
            *v += 1;
        }
        let wired = self.program.skills.get(at.skill).map(|s| &s.wired);
        let k = outcome.and_then(|o| wired?.iter().position(|w| *w == o));
        if let (Some(k), Some(e)) = (k, self.usage.edges.get_mut(at.state)) {
            if let Some(x) = e.get_mut(k) {
                *x += 1;
            }
        }
    }
}

impl Usage {
    fn zero(fsa: &Fsa) -> Usage {
        Usage {
            trials: 0,
            visits: vec![0; fsa.states.len()],
            edges: fsa.states.iter().map(|s| vec![0; s.next.len()]).collect(),
        }
    }

    fn add(mut self, other: Usage) -> Usage {
        self.trials += other.trials;
        for (a, b) in self.visits.iter_mut().zip(other.visits) {
            *a += b;
        }
        for (a, b) in self.edges.iter_mut().zip(other.edges) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self
    }
}

/// What the search knows of skill `id` of `program`.
fn signature(program: &Program, id: SkillId) -> Result<SkillSig, Diagnostic> {
    let Some(skill) = program.skills.get(id.0 as usize) else {
        return Err(internal(format!("skill index {} out of range", id.0)));
    };
    let names = |ids: &[OutcomeId]| -> Result<Vec<String>, Diagnostic> {
        ids.iter()
            .map(|&o| {
                program
                    .outcomes
                    .get(o.0 as usize)
                    .cloned()
                    .ok_or_else(|| internal(format!("outcome {} out of range", o.0)))
            })
            .collect()
    };
    Ok(SkillSig {
        id,
        name: skill.name.clone(),
        params: skill
            .params
            .iter()
            .map(|p| (p.name.clone(), p.kind.clone()))
            .collect(),
        wired: names(&skill.wired)?,
        exits: names(&skill.exits)?,
    })
}

fn internal(what: String) -> Diagnostic {
    Diagnostic::new(Code::MalformedIr, format!("internal error: {what}"))
}

impl Problem for Simulation {
    type Prepared = PreparedFsa;
    type Start = DrawnWorld;

    fn skills(&self) -> &[SkillSig] {
        &self.sigs
    }

    fn exits(&self) -> &[String] {
        &self.exits
    }

    fn endings<'a>(&'a self, prepared: &'a PreparedFsa) -> &'a [String] {
        prepared.exits()
    }

    fn prepare(&self, fsa: &Fsa) -> PreparedFsa {
        self.exe
            .prepare(fsa, self.options)
            .with_success(&self.success)
    }

    fn metrics(&self) -> &[MetricInfo] {
        &self.metrics
    }

    fn success(&self) -> &[String] {
        &self.success
    }

    fn cost(&self) -> bool {
        self.cost
    }

    fn screens(&self) -> bool {
        self.guard.is_some()
    }

    fn admissible(&self, fsa: &Fsa) -> bool {
        self.guard.as_ref().is_none_or(|g| g.admits(fsa))
    }

    fn trial(&self, prepared: &PreparedFsa, rng: &mut Rng) -> TrialOutcome {
        self.trial_result(prepared, rng).outcome
    }

    fn trials(&self, prepared: &PreparedFsa, streams: &mut [Rng], out: &mut Vec<TrialOutcome>) {
        out.clear();
        self.lockstep(prepared, None, streams, |r| out.push(r.outcome));
    }

    fn start(&self, rng: &mut Rng) -> DrawnWorld {
        with_scratch(|scratch| DrawnWorld::draw(&self.exe, scratch, rng))
    }

    fn trials_from(
        &self,
        prepared: &PreparedFsa,
        starts: &[DrawnWorld],
        streams: &mut [Rng],
        out: &mut Vec<TrialOutcome>,
    ) {
        out.clear();
        self.lockstep(prepared, Some(starts), streams, |r| out.push(r.outcome));
    }
}

/// What a lockstep run that (against its contract) left a trial without a
/// result reports for it.
fn missing_result() -> TrialResult {
    TrialResult {
        outcome: TrialOutcome {
            reward: 0.0,
            ending: crate::evolve::Ending::Fault,
            transitions: 0,
            metrics: Default::default(),
        },
        fault: Some(Fault::new(
            Code::MalformedIr,
            crate::source::Span::DETACHED,
            "internal error: a lockstep trial ended without a result",
        )),
    }
}
