//! Monitored properties: a property with a `world(...)` atom cannot be
//! decided on the abstraction, so `fsac eval` runs its DFA on every trial
//! instead and counts the trials that violate it.
//!
//! The monitor is an [`Observer`] of the trial machine, used only by the
//! pass that monitors (`Simulation::monitor`): trials without monitored
//! properties never see it, so their hot path does no extra work. It builds
//! each step's letter as the prover's product does (`props::product`): the
//! skill that runs, the state entered, the outcome returned (an automaton
//! used as a skill: at the step of its last state), the step number, the
//! world atoms on the world after the step's skill ran, and, at the end,
//! the exit or the timeout. A world atom is evaluated on the monitor's own
//! scratch with its own random stream (a copy of the world is all it
//! reads), so monitoring never moves the trial's stream.
//!
//! Counted: trials that did not fault and took at least one step. A world
//! atom that faults (a division by zero) leaves that trial uncounted for
//! that property, as a faulting metric does.

use super::bind::PreparedFsa;
use super::engine::Executable;
use super::runtime::Scratch;
use super::trial::{At, Observer, TrialResult};
use crate::check::ir::{OutcomeId, Program, SkillImpl};
use crate::check::CheckedProperty;
use crate::evolve::{wilson, Ending, Z95};
use crate::fsa::SkillId;
use crate::props::{Atom, Cmp, Dfa, Monitor};
use crate::rng::{self, Rng};

/// What one atom reads at run time.
#[derive(Clone, Copy, Debug)]
enum Probe {
    Runs(usize),
    Outcome(usize, OutcomeId),
    /// The automaton (`None`: the trial's own; `Some(i)`: `Program::automata[i]`) and state.
    State(Option<u32>, usize),
    Exit(OutcomeId),
    Timeout,
    Step(Cmp, u32),
    /// Index into `Program::rewards`.
    World(usize),
    Never,
}

/// One monitored property, its atoms as probes.
#[derive(Clone, Debug)]
struct Watched {
    name: String,
    dfa: Dfa,
    probes: Vec<Probe>,
    /// The bits of its world atoms.
    world_bits: u32,
}

/// The monitored properties of one automaton, ready to watch trials.
#[derive(Clone, Debug)]
pub struct Monitors {
    watched: Vec<Watched>,
    /// Whether each program skill is an automaton (its step runs no body).
    nested: Vec<bool>,
}

impl Monitors {
    /// The properties of `properties` that are monitored (have a world
    /// atom), bound to `program`.
    pub fn new(program: &Program, properties: &[CheckedProperty]) -> Monitors {
        let outcome = |name: &str| {
            let i = program.outcomes.iter().position(|o| o == name);
            i.map_or(OutcomeId(u32::MAX), |i| OutcomeId(i as u32))
        };
        // The automaton each skill stands for: `SkillId` → `Program::automata` index.
        let automaton_of = |s: SkillId| match program.skills.get(s.0 as usize).map(|k| &k.body) {
            Some(SkillImpl::Automaton(i)) => Some(*i),
            _ => None,
        };
        let watched = properties
            .iter()
            .filter(|p| p.property.is_monitored())
            .map(|p| {
                let probes: Vec<Probe> = p
                    .property
                    .atoms
                    .iter()
                    .map(|a| match a {
                        Atom::Runs(s) => Probe::Runs(s.0 as usize),
                        Atom::Outcome(s, o) => Probe::Outcome(s.0 as usize, outcome(o)),
                        Atom::State {
                            automaton: None,
                            state,
                        } => Probe::State(None, *state as usize),
                        Atom::State {
                            automaton: Some(a),
                            state,
                        } => match automaton_of(*a) {
                            Some(i) => Probe::State(Some(i), *state as usize),
                            None => Probe::Never,
                        },
                        Atom::Exit(e) => Probe::Exit(outcome(e)),
                        Atom::Timeout => Probe::Timeout,
                        Atom::Step(c, n) => Probe::Step(*c, *n),
                        Atom::World(r) => Probe::World(*r as usize),
                    })
                    .collect();
                let world_bits = probes
                    .iter()
                    .enumerate()
                    .filter(|(_, q)| matches!(q, Probe::World(_)))
                    .fold(0, |m, (k, _)| m | 1 << k);
                Watched {
                    name: p.name.clone(),
                    dfa: p.dfa.clone(),
                    probes,
                    world_bits,
                }
            })
            .collect();
        let nested = program
            .skills
            .iter()
            .map(|s| matches!(s.body, SkillImpl::Automaton(_)))
            .collect();
        Monitors { watched, nested }
    }

    pub fn is_empty(&self) -> bool {
        self.watched.is_empty()
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.watched.iter().map(|w| w.name.as_str())
    }
}

/// Per monitored property: trials counted and trials that violated it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MonitorTally {
    pub counted: Vec<u64>,
    pub violations: Vec<u64>,
}

impl MonitorTally {
    pub fn zero(monitors: &Monitors) -> MonitorTally {
        let n = monitors.watched.len();
        MonitorTally {
            counted: vec![0; n],
            violations: vec![0; n],
        }
    }

    pub fn merge(mut self, other: MonitorTally) -> MonitorTally {
        for (a, b) in self.counted.iter_mut().zip(other.counted) {
            *a += b;
        }
        for (a, b) in self.violations.iter_mut().zip(other.violations) {
            *a += b;
        }
        self
    }

    /// The report, one line per property, in the order they were claimed.
    pub fn finish(&self, monitors: &Monitors) -> Vec<Violations> {
        monitors
            .watched
            .iter()
            .zip(self.counted.iter().zip(&self.violations))
            .map(|(w, (&n, &v))| {
                let (lo, hi) = wilson(v, n, Z95);
                Violations {
                    property: w.name.clone(),
                    trials: n,
                    violations: v,
                    rate: if n == 0 { 0.0 } else { v as f64 / n as f64 },
                    ci95: [lo, hi],
                }
            })
            .collect()
    }
}

/// A monitored property's violation rate over the trials that did not fault
/// (`fsac eval`), with its 95% Wilson interval.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Violations {
    pub property: String,
    /// Trials counted: not faulted, at least one step, no world atom faulted.
    pub trials: u64,
    pub violations: u64,
    pub rate: f64,
    pub ci95: [f64; 2],
}

/// The observer that watches one trial at a time for every monitored property.
pub(super) struct Watch<'m> {
    exe: &'m Executable,
    monitors: &'m Monitors,
    pub(super) tally: &'m mut MonitorTally,
    runs: Vec<Monitor>,
    /// A world atom of the property faulted in this trial.
    broken: Vec<bool>,
    /// The step whose letter is being built (0: none yet).
    step: u32,
    /// The monitor's own scratch (a copy of the world) and stream.
    scratch: Scratch,
    rng: Rng,
}

impl<'m> Watch<'m> {
    pub(super) fn new(
        exe: &'m Executable,
        monitors: &'m Monitors,
        tally: &'m mut MonitorTally,
    ) -> Watch<'m> {
        let mut scratch = Scratch::new();
        scratch.reset(exe.program());
        Watch {
            exe,
            monitors,
            tally,
            runs: monitors
                .watched
                .iter()
                .map(|w| Monitor::new(&w.dfa))
                .collect(),
            broken: vec![false; monitors.watched.len()],
            step: 0,
            scratch,
            rng: rng::stream(0, &[]),
        }
    }

    /// Evaluates every world atom on `world` (the world after this step's
    /// skill) and puts its bit in this step's letters.
    fn world(&mut self, world: &[f64]) {
        let exe = self.exe;
        // An expression reads the world and never writes it: one copy serves every atom.
        self.scratch.world.clear();
        self.scratch.world.extend_from_slice(world);
        for (k, w) in self.monitors.watched.iter().enumerate() {
            if w.world_bits == 0 || self.broken[k] {
                continue;
            }
            let mut bits = 0u32;
            for (b, probe) in w.probes.iter().enumerate() {
                let Probe::World(r) = *probe else { continue };
                self.scratch.steps = 0;
                let mut rng = self.rng.clone();
                match exe.interp(&mut self.scratch, &mut rng).world_atom(r) {
                    Ok(holds) => bits |= u32::from(holds) << b,
                    Err(_) => self.broken[k] = true,
                }
            }
            self.runs[k].clear_bits(w.world_bits);
            self.runs[k].or_bits(bits);
        }
    }
}

impl Observer for Watch<'_> {
    fn drawn(&mut self, _exe: &Executable, _scratch: &Scratch) {
        for (k, w) in self.monitors.watched.iter().enumerate() {
            self.runs[k] = Monitor::new(&w.dfa);
        }
        self.broken.fill(false);
        self.step = 0;
    }

    fn entered(&mut self, at: &At<'_>, scratch: &Scratch) {
        self.step = at.step;
        for (k, w) in self.monitors.watched.iter().enumerate() {
            let mut letter = 0u32;
            for (b, probe) in w.probes.iter().enumerate() {
                let holds = match *probe {
                    Probe::Runs(s) => s == at.skill,
                    Probe::State(a, s) => a == at.automaton && s == at.state,
                    Probe::Step(c, n) => c.holds(at.step, n),
                    _ => false,
                };
                letter |= u32::from(holds) << b;
            }
            self.runs[k].step(&w.dfa, letter);
        }
        // Entering an automaton runs no body: the world after this step is
        // the world now. A body's step is read when it is left.
        if self.monitors.nested.get(at.skill).copied().unwrap_or(false) {
            self.world(&scratch.world);
        }
    }

    fn left(&mut self, at: &At<'_>, outcome: Option<OutcomeId>, scratch: &Scratch) {
        if at.step == self.step {
            self.world(&scratch.world);
        }
        // A nested automaton's exit is its state's outcome at this (its last) step.
        let Some(o) = outcome else { return };
        for (k, w) in self.monitors.watched.iter().enumerate() {
            let mut bits = 0u32;
            for (b, probe) in w.probes.iter().enumerate() {
                if let Probe::Outcome(s, want) = *probe {
                    bits |= u32::from(s == at.skill && want == o) << b;
                }
            }
            self.runs[k].or_bits(bits);
        }
    }

    fn ended(&mut self, top: &PreparedFsa, result: &TrialResult) {
        let ending = result.outcome.ending;
        if ending == Ending::Fault {
            return;
        }
        let id = top.ending_id(ending);
        for (k, w) in self.monitors.watched.iter().enumerate() {
            let mut end = 0u32;
            for (b, probe) in w.probes.iter().enumerate() {
                let holds = match *probe {
                    Probe::Exit(e) => matches!(ending, Ending::Exit(_)) && e == id,
                    Probe::Timeout => ending == Ending::Timeout,
                    _ => false,
                };
                end |= u32::from(holds) << b;
            }
            let run = std::mem::replace(&mut self.runs[k], Monitor::new(&w.dfa));
            if self.broken[k] {
                continue;
            }
            if let Some(holds) = run.end(&w.dfa, end) {
                self.tally.counted[k] += 1;
                self.tally.violations[k] += u64::from(!holds);
            }
        }
    }
}
