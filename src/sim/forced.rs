//! The driver of a trial whose skills return the outcomes a user dictates
//! (`fsac run --outcomes`): every body still runs on fsac's engine, so the
//! world moves as it would, but at step k the trial follows the k-th given
//! outcome instead of the body's. A property's counterexample lists one
//! outcome per step of the abstraction (where any skill may return any
//! outcome it declares); this replays it in the simulator, to see what the
//! world does along it.

use super::engine::Executable;
use super::runtime::Scratch;
use super::trial::{Observer, Request, Trial, TrialResult};
use super::PreparedFsa;
use crate::check::ir::OutcomeId;
use crate::rng::Rng;

/// A dictated outcome the skill of its step does not declare.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotDeclared {
    /// 1-based, as the trace and the counterexample number steps.
    pub step: u32,
    pub skill: String,
    pub outcome: String,
    /// The skill's outcomes, wired then exits.
    pub declared: Vec<String>,
}

/// One trial of `prepared` on `rng`: step `k` (1-based, nested automata's
/// steps included) follows `forced[k - 1]` when it is `Some`, else what the
/// body returned. A body that faults keeps its fault (the world cannot go
/// that way), and steps past the list follow their bodies.
pub fn run<O: Observer>(
    exe: &Executable,
    prepared: &PreparedFsa,
    rng: &mut Rng,
    scratch: &mut Scratch,
    forced: &[Option<OutcomeId>],
    obs: &mut O,
) -> Result<TrialResult, NotDeclared> {
    let program = exe.program();
    let mut trial = Trial::new(exe, prepared);
    let mut request = trial.start(scratch, rng, None, obs);
    loop {
        match request {
            Request::Done(result) => return Ok(*result),
            Request::Run { at, params } => {
                let mut answer = exe
                    .interp(scratch, rng)
                    .with_params(params)
                    .run_skill(at.skill);
                let wanted = (at.step as usize)
                    .checked_sub(1)
                    .and_then(|k| forced.get(k).copied().flatten());
                let skill = program.skills.get(at.skill);
                if let (Ok(_), Some(want), Some(skill)) = (&answer, wanted, skill) {
                    let declared = skill.wired.iter().chain(&skill.exits);
                    if !declared.clone().any(|&o| o == want) {
                        let name = |o: OutcomeId| {
                            program
                                .outcomes
                                .get(o.0 as usize)
                                .cloned()
                                .unwrap_or_default()
                        };
                        return Err(NotDeclared {
                            step: at.step,
                            skill: skill.name.clone(),
                            outcome: name(want),
                            declared: declared.map(|&o| name(o)).collect(),
                        });
                    }
                    answer = Ok(want);
                }
                request = trial.resume(answer, scratch, rng, obs);
            }
        }
    }
}
