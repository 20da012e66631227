//! Lockstep trials: many trials of one automaton run side by side, and the
//! network settles they reach are computed together (`ctrnn::LaneSettle`).
//!
//! A trial spends most of its time in settles: 30 updates in a row, each
//! waiting on a few `exp`s and divisions. One trial cannot overlap them;
//! several can. So each lane runs its trial (the same steps as
//! `PreparedFsa::run_trial`, as an explicit machine: a stack of automaton
//! frames) until it stops at a settle of a cut skill body
//! (`compile::SplitSkill`) or ends; the waiting settles of the same shape
//! and step count run as one batch; each lane then goes on from its settle.
//! A lane whose trial ends takes the next trial. Each trial draws only from
//! its own stream, in its own order, so every trial gives the bits the
//! scalar path gives (a test compares them trial by trial). Skills whose
//! settles sit deeper (in a branch, a loop or a function) run as in the
//! scalar path, settle included.

use super::compile::{split_resume, split_start, Leg, SplitSkill};
use super::ctrnn::{Ctrnn, LaneSettle, LANES};
use super::exec::{
    internal, missing_automaton, too_deep, DrawnWorld, EngineCode, Executable, PreparedFsa,
    TrialResult, MAX_NESTING,
};
use super::runtime::{Fault, Scratch, StateParams};
use crate::check::ir::{OutcomeId, SkillImpl};
use crate::evolve::Ending;
use crate::rng::Rng;

/// Trials in flight at once: enough that most batches are full.
pub const IN_FLIGHT: usize = 3 * LANES;

/// The buffers of a lockstep run, reused across runs (one per thread).
#[derive(Default)]
pub struct LockstepScratch {
    scratches: Vec<Scratch>,
    settle: LaneSettle,
    /// Lane indices of one batch.
    batch: Vec<usize>,
}

/// Runs trial `t` of `prepared` on `rngs[t]` for every `t`, putting its
/// result in `out[t]` (both slices the same length). With `starts`, trial
/// `t` takes its world from `starts[t]` instead of drawing it, and `rngs[t]`
/// is where that draw left the stream.
pub fn run(
    exe: &Executable,
    prepared: &PreparedFsa,
    starts: Option<&[DrawnWorld]>,
    rngs: &mut [Rng],
    out: &mut [Option<TrialResult>],
    ls: &mut LockstepScratch,
) {
    let n = rngs.len().min(out.len());
    let lanes_wanted = IN_FLIGHT.min(n);
    if ls.scratches.len() < lanes_wanted {
        ls.scratches.resize_with(lanes_wanted, Scratch::new);
    }
    let LockstepScratch {
        scratches,
        settle,
        batch,
    } = ls;
    let mut run = Run {
        exe,
        top: prepared,
        starts,
        next: 0,
        n,
    };
    let mut lanes: Vec<Lane<'_>> = scratches[..lanes_wanted]
        .iter_mut()
        .map(|scratch| Lane {
            trial: usize::MAX,
            scratch,
            frames: Vec::new(),
            count: 0,
            wait: None,
            result: None,
        })
        .collect();
    for lane in lanes.iter_mut() {
        run.refill(lane, rngs, out);
    }
    // The first waiting lane fixes the batch's shape; others of the same
    // shape join it, at most LANES.
    while let Some(first) = lanes.iter().position(|l| l.wait.is_some()) {
        let key = lanes[first].wait.as_ref().map(Wait::key);
        batch.clear();
        for (i, lane) in lanes.iter().enumerate().skip(first) {
            if batch.len() < LANES && lane.wait.as_ref().map(Wait::key) == key {
                batch.push(i);
            }
        }
        let Some((n_neurons, inputs, outputs, steps)) = key else {
            break;
        };
        settle.begin(n_neurons, inputs, outputs);
        for (l, &i) in batch.iter().enumerate() {
            let lane = &mut lanes[i];
            let Some(w) = &lane.wait else { continue };
            let input = lane
                .scratch
                .stack
                .get(w.start..w.start + inputs)
                .unwrap_or(&[]);
            // Checked when the lane stopped (`settle_args`), so it loads.
            let loaded = settle.load(l, w.net, input, &mut rngs[lane.trial]);
            debug_assert!(loaded, "a checked settle input did not load");
        }
        settle.run(steps);
        for (l, &i) in batch.iter().enumerate() {
            let lane = &mut lanes[i];
            let Some(w) = lane.wait.take() else { continue };
            let stack = &mut lane.scratch.stack;
            stack.truncate(w.start);
            stack.extend(settle.output(l));
            let rng = &mut rngs[lane.trial];
            let next = {
                let mut it = exe.interp(lane.scratch, rng).with_params(w.params);
                let r = split_resume(&mut it, w.split, w.site, w.start);
                resolve(&it, w.skill, w.split, w.params, r)
            };
            match next {
                Next::Wait(w) => lane.wait = Some(w),
                Next::Outcome(r) => {
                    if run.after(lane, rng, r) {
                        run.advance(lane, rng);
                    }
                    if lane.wait.is_none() {
                        run.finish_and_refill(lane, rngs, out);
                    }
                }
            }
        }
    }
}

/// What a cut body's leg means for its lane.
enum Next<'a> {
    /// Wait at this settle.
    Wait(Wait<'a>),
    /// The skill ended with this outcome (or fault), as `run_skill` reads it.
    Outcome(Result<OutcomeId, Fault>),
}

/// The leg `r` of skill `skill`'s cut body (`split`, run with `params`).
fn resolve<'a>(
    it: &super::runtime::Interp<'_>,
    skill: usize,
    split: &'a SplitSkill,
    params: StateParams<'a>,
    r: super::runtime::R<Leg>,
) -> Next<'a> {
    match r {
        Ok(Leg::Settle {
            site,
            param,
            start,
            steps,
        }) => match net_of(params, param) {
            Some(net) => Next::Wait(Wait {
                skill,
                split,
                params,
                site,
                net,
                start,
                steps,
            }),
            None => Next::Outcome(Err(internal("settle on no network"))),
        },
        Ok(Leg::Done(v)) => Next::Outcome(it.skill_outcome(skill, Ok(v))),
        // A `return` (its outcome) or a fault.
        Err(u) => Next::Outcome(it.skill_outcome(skill, Err(u))),
    }
}

struct Run<'a> {
    exe: &'a Executable,
    top: &'a PreparedFsa,
    /// The trials' worlds, when drawn beforehand.
    starts: Option<&'a [DrawnWorld]>,
    /// The next trial to start.
    next: usize,
    n: usize,
}

/// One trial in flight.
struct Lane<'a> {
    /// Index into the run's streams and results (`usize::MAX`: idle).
    trial: usize,
    scratch: &'a mut Scratch,
    /// The automata being run, the trial's own at the bottom.
    frames: Vec<Frame<'a>>,
    /// Skill executions so far, at any depth.
    count: u32,
    /// Set while the lane waits at a settle.
    wait: Option<Wait<'a>>,
    /// The result of a trial that ended, until it is stored.
    result: Option<TrialResult>,
}

#[derive(Clone, Copy)]
struct Frame<'a> {
    fsa: &'a PreparedFsa,
    cur: usize,
    /// Executions of this automaton's states in this run of it.
    own: u32,
}

/// A lane stopped at a settle.
struct Wait<'a> {
    skill: usize,
    split: &'a SplitSkill,
    params: StateParams<'a>,
    site: usize,
    net: &'a Ctrnn,
    start: usize,
    steps: u32,
}

impl Wait<'_> {
    /// What a batch shares: the network's shape and the step count.
    fn key(&self) -> (usize, usize, usize, u32) {
        (
            self.net.len(),
            self.net.inputs(),
            self.net.outputs(),
            self.steps,
        )
    }
}

impl<'a> Run<'a> {
    /// Stores a finished lane's result and starts the next trial on it.
    fn finish_and_refill(
        &mut self,
        lane: &mut Lane<'a>,
        rngs: &mut [Rng],
        out: &mut [Option<TrialResult>],
    ) {
        if let Some(r) = lane.result.take() {
            if let Some(slot) = out.get_mut(lane.trial) {
                *slot = Some(r);
            }
        }
        self.refill(lane, rngs, out);
    }

    /// Starts trials on the lane until one waits at a settle or none is left.
    fn refill(&mut self, lane: &mut Lane<'a>, rngs: &mut [Rng], out: &mut [Option<TrialResult>]) {
        loop {
            lane.trial = usize::MAX;
            if self.next >= self.n {
                return;
            }
            let t = self.next;
            self.next += 1;
            lane.trial = t;
            let rng = &mut rngs[t];
            let start = self.starts.and_then(|s| s.get(t));
            self.begin(lane, rng, start);
            if lane.wait.is_some() {
                return;
            }
            if let (Some(r), Some(slot)) = (lane.result.take(), out.get_mut(t)) {
                *slot = Some(r);
            }
        }
    }

    /// Starts a trial: the world (drawn, or `start`'s), then states until a
    /// settle or the end.
    fn begin(&self, lane: &mut Lane<'a>, rng: &mut Rng, start: Option<&DrawnWorld>) {
        let (exe, top) = (self.exe, self.top);
        lane.scratch.reset(&exe.program);
        lane.frames.clear();
        lane.count = 0;
        lane.wait = None;
        if let Some(f) = &top.invalid {
            lane.result = Some(top.ended_early(f.clone()));
            return;
        }
        let world = match start {
            Some(drawn) => drawn.load(lane.scratch),
            None => exe.interp(lane.scratch, rng).draw_world(),
        };
        if let Err(f) = world {
            lane.result = Some(top.ended_early(f));
            return;
        }
        lane.frames.push(Frame {
            fsa: top,
            cur: top.start,
            own: 0,
        });
        self.advance(lane, rng);
    }

    /// Runs states until the lane waits at a settle or its trial ends.
    fn advance(&self, lane: &mut Lane<'a>, rng: &mut Rng) {
        let exe = self.exe;
        let program = &exe.program;
        let top_limit = self.top.options().limit;
        loop {
            let depth = lane.frames.len().saturating_sub(1) as u32;
            let Some(frame) = lane.frames.last_mut() else {
                return self.end(lane, rng, Ending::Fault, Some(internal("no automaton")));
            };
            let fsa = frame.fsa;
            if lane.count >= top_limit || frame.own >= fsa.options().limit {
                return self.end(lane, rng, Ending::Timeout, None);
            }
            let Some(st) = fsa.states.get(frame.cur) else {
                let f = internal("state index out of range");
                return self.end(lane, rng, Ending::Fault, Some(f));
            };
            let Some(skill) = program.skills.get(st.skill) else {
                let f = internal("skill index out of range");
                return self.end(lane, rng, Ending::Fault, Some(f));
            };
            lane.count += 1;
            frame.own += 1;
            let r = match &skill.body {
                SkillImpl::Automaton(i) => match exe.automata.get(*i as usize) {
                    Some(_) if depth >= MAX_NESTING => Err(too_deep(skill)),
                    Some(inner) => {
                        if let Some(f) = &inner.invalid {
                            return self.end(lane, rng, Ending::Fault, Some(f.clone()));
                        }
                        lane.frames.push(Frame {
                            fsa: inner,
                            cur: inner.start,
                            own: 0,
                        });
                        continue;
                    }
                    None => Err(missing_automaton(skill)),
                },
                SkillImpl::Body(_) => {
                    let params = st.params();
                    let split = match &exe.engine {
                        EngineCode::Compiled(c) => c.split.get(st.skill).and_then(Option::as_ref),
                        #[cfg(feature = "reference")]
                        EngineCode::Walk => None,
                    };
                    let mut it = exe.interp(lane.scratch, rng).with_params(params);
                    match split {
                        None => it.run_skill(st.skill),
                        Some(split) => {
                            it.enter_top_frame(skill.n_locals);
                            let r = split_start(&mut it, split);
                            match resolve(&it, st.skill, split, params, r) {
                                Next::Wait(w) => {
                                    lane.wait = Some(w);
                                    return;
                                }
                                Next::Outcome(r) => r,
                            }
                        }
                    }
                }
            };
            if !self.after(lane, rng, r) {
                return;
            }
        }
    }

    /// Follows outcome `r` of the current state (out of any nested runs
    /// that exit); `false` when the trial ended.
    fn after(&self, lane: &mut Lane<'a>, rng: &mut Rng, mut r: Result<OutcomeId, Fault>) -> bool {
        let program = &self.exe.program;
        loop {
            let Some(frame) = lane.frames.last_mut() else {
                self.end(lane, rng, Ending::Fault, Some(internal("no automaton")));
                return false;
            };
            let fsa = frame.fsa;
            match fsa.next_of(program, frame.cur, r) {
                Ok(i) => {
                    frame.cur = i;
                    return true;
                }
                Err((Ending::Exit(e), _)) if lane.frames.len() > 1 => {
                    lane.frames.pop();
                    r = Ok(fsa.exit_outcome(e));
                }
                Err((ending, fault)) => {
                    self.end(lane, rng, ending, fault);
                    return false;
                }
            }
        }
    }

    /// Ends the lane's trial: the reward on the final world.
    fn end(&self, lane: &mut Lane<'a>, rng: &mut Rng, ending: Ending, fault: Option<Fault>) {
        lane.frames.clear();
        lane.wait = None;
        let r = self
            .top
            .conclude(self.exe, rng, lane.scratch, ending, fault, lane.count, None);
        lane.result = Some(r);
    }
}

/// The network of parameter `param`.
fn net_of(params: StateParams<'_>, param: usize) -> Option<&Ctrnn> {
    params.nets.get(param).and_then(Option::as_ref)
}
