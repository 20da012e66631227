//! `Simulation`: an interpreted program as the search's `Problem`.
//!
//! An `evolve` item names the skills the search may use. The search numbers
//! them 0..n in that order: **`SkillId(k)` in an `Fsa` given to
//! `Simulation::prepare` means `program.skills[skills[k]]`**, where `skills`
//! is the subset passed to [`Simulation::new`], and `Problem::skills()[k]` is
//! that skill's signature. `Ending::Exit(i)` indexes `Problem::exits()`: the
//! union of the chosen skills' exit outcomes, in first-seen order.

use super::api::{Problem, SkillSig, TrialOutcome};
use super::interp::Scratch;
use super::rng::Rng;
use crate::check::ir::Program;
use crate::check::{CheckedEvolve, CheckedFsa};
use crate::diag::{Code, Diagnostic};
use crate::fsa::exec::{PreparedFsa, RunOptions, TrialResult};
use crate::fsa::stats::{EvalStats, StatsBuilder};
use crate::fsa::Fsa;
use std::cell::RefCell;
use std::sync::Arc;

thread_local! {
    // One scratch per worker thread: trials allocate nothing once it is warm.
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::new());
}

/// A program, a skill subset, a reward and a transition limit.
#[derive(Clone, Debug)]
pub struct Simulation {
    program: Program,
    skills: Vec<usize>,
    sigs: Vec<SkillSig>,
    exits: Vec<String>,
    options: RunOptions,
    /// Automata that states may run as skills (`with_automata`).
    automata: Arc<Vec<PreparedFsa>>,
}

impl Simulation {
    /// `skills`: indices into `program.skills` the search may use (the
    /// `SkillId` mapping above); `reward`: index into `program.rewards`, or
    /// `None` for 1.0 on the exit `success` and 0.0 otherwise; `limit`: the
    /// transition limit L. Small function calls are inlined here, once
    /// (`sim::inline`), and the program is compiled to closures
    /// (`sim::compile`); neither changes any result.
    pub fn new(
        program: Program,
        skills: Vec<usize>,
        reward: Option<usize>,
        limit: u32,
    ) -> Result<Simulation, Diagnostic> {
        let mut sigs = Vec::with_capacity(skills.len());
        let mut exits: Vec<String> = Vec::new();
        let name = |id: crate::check::ir::OutcomeId| program.outcomes.get(id.0 as usize).cloned();
        for &k in &skills {
            let Some(skill) = program.skills.get(k) else {
                return Err(Diagnostic::new(
                    Code::MalformedIr,
                    format!("internal error: skill index {k} out of range"),
                ));
            };
            let names = |ids: &[crate::check::ir::OutcomeId]| -> Result<Vec<String>, Diagnostic> {
                ids.iter()
                    .map(|&o| {
                        name(o).ok_or_else(|| {
                            Diagnostic::new(
                                Code::MalformedIr,
                                format!("internal error: outcome {} out of range", o.0),
                            )
                        })
                    })
                    .collect()
            };
            let wired = names(&skill.wired)?;
            let skill_exits = names(&skill.exits)?;
            for e in &skill_exits {
                if !exits.contains(e) {
                    exits.push(e.clone());
                }
            }
            sigs.push(SkillSig {
                name: skill.name.clone(),
                wired,
                exits: skill_exits,
                n_genes: skill.params.iter().map(|p| p.kind.n_genes()).sum(),
            });
        }
        if let Some(r) = reward {
            if r >= program.rewards.len() {
                return Err(Diagnostic::new(
                    Code::MalformedIr,
                    format!("internal error: reward index {r} out of range"),
                ));
            }
        }
        let mut program = program;
        super::inline::inline_calls(&mut program);
        super::compile::attach(&mut program);
        Ok(Simulation {
            skills,
            sigs,
            exits,
            options: RunOptions { limit, reward },
            // The program's own automata; `with_automata` may replace them.
            automata: PreparedFsa::automata_of(&program),
            program,
        })
    }

    /// The simulation an `evolve` item describes: its skills (table rows are
    /// `program.skills` indices), its reward, and its `max_transitions`
    /// setting (the search's default when absent).
    pub fn from_evolve(program: Program, item: &CheckedEvolve) -> Result<Simulation, Diagnostic> {
        let skills = item.skills.iter().map(|s| s.0 as usize).collect();
        Simulation::new(program, skills, item.reward, item.settings.max_transitions)
    }

    /// Lets states run automata as skills: `automata` is the checker's
    /// `Checked::fsas` (`SkillImpl::Automaton(i)` is `automata[i]`); they are
    /// prepared once here (see `PreparedFsa::with_automata`).
    pub fn with_automata(mut self, automata: &[CheckedFsa]) -> Simulation {
        let prepared = automata
            .iter()
            .map(|c| {
                let options = RunOptions {
                    limit: c.limit.unwrap_or(u32::MAX),
                    reward: None,
                };
                PreparedFsa::new(&self.program, &c.fsa, options)
            })
            .collect();
        self.automata = Arc::new(prepared);
        self
    }

    pub fn program(&self) -> &Program {
        &self.program
    }

    /// The same simulation run by walking the IR tree instead of the
    /// compiled closures: the same trials, slower (benchmarks and tests).
    pub fn walking_the_tree(mut self) -> Simulation {
        self.program.code = None;
        self
    }

    /// Indices into `program.skills`, in `SkillId` order.
    pub fn skill_map(&self) -> &[usize] {
        &self.skills
    }

    pub fn options(&self) -> RunOptions {
        self.options
    }

    /// One trial with its fault, for reports (`trial` drops the fault).
    pub fn trial_result(&self, prepared: &PreparedFsa, rng: &mut Rng) -> TrialResult {
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut scratch) => prepared.run_trial(&self.program, rng, &mut scratch, None),
            // Only if a trial re-entered this thread's scratch: use a fresh one.
            Err(_) => prepared.run_trial(&self.program, rng, &mut Scratch::new(), None),
        })
    }

    /// Runs `trials` trials of `fsa` one after another on one stream.
    pub fn evaluate_on(&self, fsa: &Fsa, trials: u32, rng: &mut Rng) -> EvalStats {
        let prepared = self.prepare(fsa);
        let mut stats = StatsBuilder::new(&self.exits);
        for _ in 0..trials {
            let r = self.trial_result(&prepared, rng);
            stats.add(&r.outcome, r.fault.as_ref());
        }
        stats.finish()
    }

    /// Runs `trials` trials of `fsa` in parallel on the held-out streams
    /// `[tag::TEST, t]` of `seed` (see `fsa::exec::evaluate`).
    pub fn evaluate(&self, fsa: &Fsa, trials: u32, seed: u64) -> EvalStats {
        crate::fsa::exec::evaluate(&self.program, &self.prepare(fsa), trials, seed)
    }
}

impl Problem for Simulation {
    type Prepared = PreparedFsa;

    fn skills(&self) -> &[SkillSig] {
        &self.sigs
    }

    fn exits(&self) -> &[String] {
        &self.exits
    }

    fn prepare(&self, fsa: &Fsa) -> PreparedFsa {
        PreparedFsa::with_skill_map(&self.program, fsa, &self.skills, &self.exits, self.options)
            .with_prepared_automata(self.automata.clone())
    }

    fn trial(&self, prepared: &PreparedFsa, rng: &mut Rng) -> TrialOutcome {
        self.trial_result(prepared, rng).outcome
    }
}
