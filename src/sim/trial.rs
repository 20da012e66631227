//! The trial machine: the only code that steps an automaton.
//!
//! A [`Trial`] starts from a drawn world and, each time it is resumed with
//! the outcome of the skill it asked for, answers with its next
//! [`Request`]: run this state's skill body, or the trial's result. It
//! alone decides everything about stepping: the trial's transition limit
//! and each nested automaton's own limit, the nesting depth, where an
//! outcome leads (`bind::PreparedFsa::next_of`), broken exits, the
//! transition count, the frames of nested automata, the ending and its
//! reward. Drivers only answer its requests: the scalar driver ([`run`])
//! runs each body on fsac's engine, `lockstep` runs many trials side by
//! side and batches their network settles, `bridge` sends robot skills to a
//! robot. What a driver wants to see of a trial (a trace, per-state counts,
//! a robot log) it sees through an [`Observer`].
//!
//! Counting: one counter counts every skill execution at any depth, the
//! entry of an automaton used as a skill included; a nested automaton's
//! `limit` bounds the executions of its own states within one entry.
//! Running out of either, or a fault at any depth, ends the whole trial
//! (`docs/reuse.md`).
//!
//! The fault rule: **a trial that ends in a fault scores 0.0**, and its
//! reward is not evaluated (a reward that faults makes the trial a fault
//! too). `docs/cli.md` and `docs/language.md` say the same. Metrics are
//! evaluated after the reward, on a trial that did not fault; a faulted
//! trial counts in none, and a metric that faults counts in none but
//! leaves the trial as it was.

use super::bind::{internal, missing_automaton, too_deep, PreparedFsa, MAX_NESTING};
use super::engine::Executable;
use super::runtime::{Fault, Scratch, StateParams};
use crate::check::ir::{OutcomeId, SkillImpl};
use crate::evolve::{Ending, Metrics, TrialOutcome, MAX_METRICS};
use crate::rng::Rng;

/// A world drawn from a trial's stream, kept to start that trial again
/// under other automata (`Problem::start`): the world's values, or the
/// fault its draw ended in.
#[derive(Clone, Debug)]
pub struct DrawnWorld(Result<(Box<[f64]>, u64), Fault>);

impl DrawnWorld {
    /// Draws a world from `rng` on `scratch` (reset first), leaving `rng`
    /// where a trial's first state begins.
    pub fn draw(exe: &Executable, scratch: &mut Scratch, rng: &mut Rng) -> DrawnWorld {
        scratch.reset(exe.program());
        let drawn = exe.interp(scratch, rng).draw_world();
        // The draw's steps count toward the trial's budget, as in a trial
        // that draws its own world.
        DrawnWorld(drawn.map(|()| (scratch.world.as_slice().into(), scratch.steps)))
    }

    /// Puts the world into a freshly reset `scratch`, as a draw would have
    /// left it; the draw's fault, if it ended in one.
    fn load(&self, scratch: &mut Scratch) -> Result<(), Fault> {
        match &self.0 {
            Ok((world, steps)) => {
                scratch.world.clear();
                scratch.world.extend_from_slice(world);
                scratch.steps = *steps;
                Ok(())
            }
            Err(f) => Err(f.clone()),
        }
    }
}

/// One trial's result: the search's outcome plus the fault, if it ended in one.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub outcome: TrialOutcome,
    pub fault: Option<Fault>,
}

/// A state of the trial: where it is and which skill it runs.
#[derive(Clone, Copy, Debug)]
pub struct At<'a> {
    /// The automaton the state belongs to.
    pub fsa: &'a PreparedFsa,
    /// `None`: the trial's own automaton; `Some(i)`: `Program::automata[i]`.
    pub automaton: Option<u32>,
    /// Index into the automaton's states.
    pub state: usize,
    /// Index into `Program::skills`.
    pub skill: usize,
    /// 1-based: the number of skills run so far in the trial, this one included.
    pub step: u32,
    /// 0 for the trial's own automaton, 1 for an automaton it runs as a skill, ...
    pub depth: usize,
}

/// What a trial asks of its driver.
#[derive(Debug)]
pub enum Request<'a> {
    /// Run the body of `at.skill` with `params` (on fsac's engine, or on a
    /// robot) and resume the trial with the outcome it returned, or its fault.
    Run { at: At<'a>, params: StateParams<'a> },
    /// The trial ended.
    /// Boxed: a request is moved at every step, and a result is large.
    Done(Box<TrialResult>),
}

/// What a driver sees of a trial, as it runs. Every hook does nothing by
/// default; `()` is the observer that sees nothing.
pub trait Observer {
    /// Whether [`Observer::entered`] and [`Observer::left`] do anything: the
    /// machine skips building their arguments for an observer that sees
    /// no states (the search's trials).
    const SEES_STATES: bool = true;
    /// The world is drawn (or loaded), before the first state runs.
    fn drawn(&mut self, _exe: &Executable, _scratch: &Scratch) {}
    /// A state begins: its skill is about to run (or its automaton to start).
    fn entered(&mut self, _at: &At<'_>, _scratch: &Scratch) {}
    /// A state finished with `outcome` (`None`: a fault). The steps of a
    /// nested automaton finish before the state that ran it; a state whose
    /// nested run ended the whole trial never finishes.
    fn left(&mut self, _at: &At<'_>, _outcome: Option<OutcomeId>, _scratch: &Scratch) {}
    /// The trial ended with `result` (the reward scored).
    fn ended(&mut self, _top: &PreparedFsa, _result: &TrialResult) {}
}

impl Observer for () {
    const SEES_STATES: bool = false;
}

/// The frames a trial keeps below the running one: its own automaton's and
/// up to `MAX_NESTING - 1` nested ones'.
const PARENTS: usize = MAX_NESTING as usize;

/// One automaton being run.
#[derive(Clone, Copy, Debug)]
struct Frame<'a> {
    fsa: &'a PreparedFsa,
    automaton: Option<u32>,
    cur: usize,
    /// Executions of this automaton's states in this run of it.
    own: u32,
    /// The trial's step number of the state `cur` while it runs.
    step: u32,
}

/// One trial of an automaton bound to an executable. Fixed-size frames: a
/// trial allocates nothing. The running frame is a field of its own, so
/// that a step touches no array.
#[derive(Debug)]
pub struct Trial<'a> {
    exe: &'a Executable,
    top: &'a PreparedFsa,
    /// The automaton running now (when `depth > 0`).
    cur: Frame<'a>,
    /// The frames below it, `parents[..depth - 1]`.
    parents: [Option<Frame<'a>>; PARENTS],
    /// Frames in use, the running one included; 0 before the first state
    /// and after the end.
    depth: usize,
    /// Skill executions so far, at any depth.
    count: u32,
}

impl<'a> Trial<'a> {
    pub fn new(exe: &'a Executable, top: &'a PreparedFsa) -> Trial<'a> {
        Trial {
            exe,
            top,
            cur: Frame {
                fsa: top,
                automaton: None,
                cur: top.start,
                own: 0,
                step: 0,
            },
            parents: [None; PARENTS],
            depth: 0,
            count: 0,
        }
    }

    /// Begins the trial on `scratch` (reset first): the world drawn from
    /// `rng`, or `start`'s. `Some(result)` when the trial ended there (an
    /// automaton that does not fit the program, a world that faulted);
    /// otherwise [`Trial::proceed`] runs its first state.
    pub fn begin<O: Observer>(
        &mut self,
        scratch: &mut Scratch,
        rng: &mut Rng,
        start: Option<&DrawnWorld>,
        obs: &mut O,
    ) -> Option<TrialResult> {
        let exe = self.exe;
        scratch.reset(exe.program());
        self.depth = 0;
        self.count = 0;
        if let Some(f) = self.top.invalid() {
            return Some(self.end(Ending::Fault, Some(f.clone()), scratch, rng, obs));
        }
        let world = match start {
            Some(drawn) => drawn.load(scratch),
            None => exe.interp(scratch, rng).draw_world(),
        };
        if let Err(f) = world {
            return Some(self.end(Ending::Fault, Some(f), scratch, rng, obs));
        }
        obs.drawn(exe, scratch);
        None
    }

    /// Runs the trial from its start state, after [`Trial::begin`].
    pub fn proceed<O: Observer>(
        &mut self,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> Request<'a> {
        self.depth = 0;
        self.push(self.top, None);
        self.advance(scratch, rng, obs)
    }

    /// [`Trial::begin`], then [`Trial::proceed`].
    pub fn start<O: Observer>(
        &mut self,
        scratch: &mut Scratch,
        rng: &mut Rng,
        start: Option<&DrawnWorld>,
        obs: &mut O,
    ) -> Request<'a> {
        match self.begin(scratch, rng, start, obs) {
            Some(done) => Request::Done(Box::new(done)),
            None => self.proceed(scratch, rng, obs),
        }
    }

    /// Goes on after the skill of the last `Request::Run` returned `answer`.
    #[inline]
    pub fn resume<O: Observer>(
        &mut self,
        answer: Result<OutcomeId, Fault>,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> Request<'a> {
        match self.follow(answer, scratch, rng, obs) {
            Some(done) => Request::Done(Box::new(done)),
            None => self.advance(scratch, rng, obs),
        }
    }

    /// Ends the trial now, with `fault` (a driver that cannot go on: a robot
    /// that stopped answering before the first state).
    pub fn abort<O: Observer>(
        &mut self,
        fault: Fault,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> TrialResult {
        self.end(Ending::Fault, Some(fault), scratch, rng, obs)
    }

    /// Runs `fsa` from its start, on top of the running frame (if any).
    /// The caller has checked the nesting, so there is room.
    fn push(&mut self, fsa: &'a PreparedFsa, automaton: Option<u32>) {
        if let Some(d) = self.depth.checked_sub(1) {
            match self.parents.get_mut(d) {
                Some(slot) => *slot = Some(self.cur),
                None => return,
            }
        }
        self.cur = Frame {
            fsa,
            automaton,
            cur: fsa.start,
            own: 0,
            step: 0,
        };
        self.depth += 1;
    }

    /// Ends the running frame; `false` when there was no frame below it.
    fn pop(&mut self) -> bool {
        let below = self.depth.checked_sub(2);
        match below
            .and_then(|d| self.parents.get_mut(d))
            .and_then(Option::take)
        {
            Some(frame) => {
                self.cur = frame;
                self.depth -= 1;
                true
            }
            None => false,
        }
    }

    fn at(&self, frame: &Frame<'a>) -> At<'a> {
        At {
            fsa: frame.fsa,
            automaton: frame.automaton,
            state: frame.cur,
            skill: frame
                .fsa
                .states
                .get(frame.cur)
                .map_or(usize::MAX, |s| s.skill),
            step: frame.step,
            depth: self.depth.saturating_sub(1),
        }
    }

    /// Runs states until one needs its body run, or the trial ends.
    fn advance<O: Observer>(
        &mut self,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> Request<'a> {
        let exe = self.exe;
        let program = exe.program();
        let top_limit = self.top.options().limit;
        loop {
            let Some(nested) = self.depth.checked_sub(1) else {
                let f = internal("no automaton");
                return self.ended(Ending::Fault, Some(f), scratch, rng, obs);
            };
            let fsa = self.cur.fsa;
            if self.count >= top_limit || self.cur.own >= fsa.options().limit {
                return self.ended(Ending::Timeout, None, scratch, rng, obs);
            }
            let Some(st) = fsa.states.get(self.cur.cur) else {
                let f = internal("state index out of range");
                return self.ended(Ending::Fault, Some(f), scratch, rng, obs);
            };
            let Some(skill) = program.skills.get(st.skill) else {
                let f = internal("skill index out of range");
                return self.ended(Ending::Fault, Some(f), scratch, rng, obs);
            };
            self.count += 1;
            self.cur.own += 1;
            self.cur.step = self.count;
            let at = At {
                fsa,
                automaton: self.cur.automaton,
                state: self.cur.cur,
                skill: st.skill,
                step: self.count,
                depth: nested,
            };
            if O::SEES_STATES {
                obs.entered(&at, scratch);
            }
            let answer = match &skill.body {
                SkillImpl::Automaton(i) => match exe.automata.get(*i as usize) {
                    Some(_) if nested >= MAX_NESTING as usize => Err(too_deep(skill)),
                    Some(inner) => {
                        if let Some(f) = inner.invalid() {
                            let f = Some(f.clone());
                            return self.ended(Ending::Fault, f, scratch, rng, obs);
                        }
                        self.push(inner, Some(*i));
                        continue;
                    }
                    None => Err(missing_automaton(skill)),
                },
                SkillImpl::Body(_) => {
                    return Request::Run {
                        at,
                        params: st.params(),
                    }
                }
            };
            if let Some(done) = self.follow(answer, scratch, rng, obs) {
                return Request::Done(Box::new(done));
            }
        }
    }

    /// Follows the current state's outcome `answer`, out of every nested
    /// run that it makes exit; `Some(result)` when the trial ended.
    fn follow<O: Observer>(
        &mut self,
        mut answer: Result<OutcomeId, Fault>,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> Option<TrialResult> {
        let program = self.exe.program();
        loop {
            if self.depth == 0 {
                let f = internal("no automaton");
                return Some(self.end(Ending::Fault, Some(f), scratch, rng, obs));
            }
            let frame = self.cur;
            let outcome = answer.as_ref().ok().copied();
            let next = frame.fsa.next_of(program, frame.cur, answer);
            if O::SEES_STATES {
                obs.left(&self.at(&frame), outcome, scratch);
            }
            match next {
                Ok(i) => {
                    self.cur.cur = i;
                    return None;
                }
                Err((Ending::Exit(e), _)) if self.depth > 1 => {
                    if !self.pop() {
                        let f = internal("a nested automaton without its parent");
                        return Some(self.end(Ending::Fault, Some(f), scratch, rng, obs));
                    }
                    answer = Ok(frame.fsa.exit_outcome(e));
                }
                Err((ending, fault)) => return Some(self.end(ending, fault, scratch, rng, obs)),
            }
        }
    }

    /// Ends the trial with `ending` (and `fault`): the reward, by the one
    /// fault rule (see the module header).
    /// [`Trial::end`] as the request that says so.
    fn ended<O: Observer>(
        &mut self,
        ending: Ending,
        fault: Option<Fault>,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> Request<'a> {
        Request::Done(Box::new(self.end(ending, fault, scratch, rng, obs)))
    }

    fn end<O: Observer>(
        &mut self,
        ending: Ending,
        fault: Option<Fault>,
        scratch: &mut Scratch,
        rng: &mut Rng,
        obs: &mut O,
    ) -> TrialResult {
        self.depth = 0;
        let top = self.top;
        let transitions = self.count;
        let (ending, reward, fault) = match (ending, top.options().reward) {
            (Ending::Fault, _) => (Ending::Fault, 0.0, fault),
            (ending, None) => {
                let success = top.is_success(ending);
                (ending, if success { 1.0 } else { 0.0 }, fault)
            }
            (ending, Some(r)) => {
                let id = top.ending_id(ending);
                match self.exe.interp(scratch, rng).reward(r, id, transitions) {
                    Ok(v) => (ending, v, fault),
                    Err(f) => (Ending::Fault, 0.0, fault.or(Some(f))),
                }
            }
        };
        let metrics = if ending == Ending::Fault {
            Metrics::default()
        } else {
            self.metrics(top.ending_id(ending), transitions, scratch, rng)
        };
        let result = TrialResult {
            outcome: TrialOutcome {
                reward,
                ending,
                transitions,
                metrics,
            },
            fault,
        };
        obs.ended(top, &result);
        result
    }

    /// The program's metrics on the world the trial left, after the
    /// reward: each on a copy of the stream, so a metric never moves the
    /// trial's stream (nor the search), and one that faults is left
    /// uncounted rather than faulting the trial.
    fn metrics(
        &self,
        ending: OutcomeId,
        transitions: u32,
        scratch: &mut Scratch,
        rng: &Rng,
    ) -> Metrics {
        let mut out = Metrics::default();
        let metrics = self.exe.program().rewards.iter().enumerate();
        let metrics = metrics.filter(|(_, r)| r.role.is_metric());
        for (k, (i, _)) in metrics.enumerate().take(MAX_METRICS) {
            let mut copy = rng.clone();
            if let Ok(v) = self
                .exe
                .interp(scratch, &mut copy)
                .reward(i, ending, transitions)
            {
                out.set(k, v);
            }
        }
        out
    }
}

/// Draws a world from `rng` on `scratch` and scores `reward` on it as if
/// the trial had timed out before its first state: whether anything can
/// score at all (`Simulation::world_and_reward_fault`).
pub fn score_at_once(
    exe: &Executable,
    reward: Option<usize>,
    scratch: &mut Scratch,
    rng: &mut Rng,
) -> Result<(), Fault> {
    let program = exe.program();
    let timeout = program
        .outcomes
        .iter()
        .position(|o| o == "timeout")
        .map_or(OutcomeId(u32::MAX), |i| OutcomeId(i as u32));
    scratch.reset(program);
    let mut it = exe.interp(scratch, rng);
    it.draw_world()?;
    match reward {
        Some(r) => it.reward(r, timeout, 0).map(|_| ()),
        None => Ok(()),
    }
}

/// The scalar driver: one trial of `prepared` on `rng` and `scratch`, each
/// body run on fsac's engine as the trial asks. With `start`, the world is
/// `start`'s instead of drawn.
pub fn run<O: Observer>(
    exe: &Executable,
    prepared: &PreparedFsa,
    rng: &mut Rng,
    scratch: &mut Scratch,
    start: Option<&DrawnWorld>,
    obs: &mut O,
) -> TrialResult {
    let mut trial = Trial::new(exe, prepared);
    let mut request = trial.start(scratch, rng, start, obs);
    loop {
        match request {
            Request::Done(result) => return *result,
            Request::Run { at, params } => {
                let answer = exe
                    .interp(scratch, rng)
                    .with_params(params)
                    .run_skill(at.skill);
                request = trial.resume(answer, scratch, rng, obs);
            }
        }
    }
}
