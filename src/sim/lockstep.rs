//! Lockstep trials: many trials of one automaton run side by side, and the
//! network settles they reach are computed together (`ctrnn::LaneSettle`).
//!
//! A trial spends most of its time in settles: 30 updates in a row, each
//! waiting on a few `exp`s and divisions. One trial cannot overlap them;
//! several can. So this driver keeps several trials of the trial machine
//! (`trial::Trial`) in flight, one per lane, and answers their requests: a
//! body with a top-level settle (`compile::SplitSkill`) runs up to the
//! settle and waits; the waiting settles of the same shape and step count
//! run as one batch; each lane's body then goes on from its settle, and its
//! outcome goes back to its trial. A lane whose trial ends takes the next
//! trial. Each trial draws only from its own stream, in its own order, so
//! every trial gives the bits the scalar driver gives (a test compares them
//! trial by trial). Skills whose settles sit deeper (in a branch, a loop or
//! a function) run as in the scalar driver, settle included. Stepping
//! (limits, nesting, endings, the reward) is the trial machine's alone.

use super::bind::{internal, PreparedFsa};
use super::compile::{split_resume, split_start, Leg, SplitSkill};
use super::ctrnn::{Ctrnn, LaneSettle, LANES};
use super::engine::Executable;
use super::runtime::{Fault, Scratch, StateParams};
use super::trial::{DrawnWorld, Request, Trial, TrialResult};
use crate::check::ir::OutcomeId;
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
            machine: Trial::new(exe, prepared),
            scratch,
            wait: None,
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
                    let request = lane.machine.resume(r, lane.scratch, rng, &mut ());
                    if let Some(done) = run.answer(lane, rng, request) {
                        run.store(lane.trial, done, out);
                        run.refill(lane, rngs, out);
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
    machine: Trial<'a>,
    scratch: &'a mut Scratch,
    /// Set while the lane waits at a settle.
    wait: Option<Wait<'a>>,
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
    fn store(&self, trial: usize, result: TrialResult, out: &mut [Option<TrialResult>]) {
        if let Some(slot) = out.get_mut(trial) {
            *slot = Some(result);
        }
    }

    /// Starts trials on the lane until one waits at a settle or none is left.
    fn refill(&mut self, lane: &mut Lane<'a>, rngs: &mut [Rng], out: &mut [Option<TrialResult>]) {
        loop {
            lane.trial = usize::MAX;
            lane.wait = None;
            if self.next >= self.n {
                return;
            }
            let t = self.next;
            self.next += 1;
            lane.trial = t;
            let rng = &mut rngs[t];
            let start = self.starts.and_then(|s| s.get(t));
            lane.machine = Trial::new(self.exe, self.top);
            let request = lane.machine.start(lane.scratch, rng, start, &mut ());
            match self.answer(lane, rng, request) {
                None => return,
                Some(done) => self.store(t, done, out),
            }
        }
    }

    /// Answers the lane's trial until it waits at a settle (`None`) or ends.
    fn answer(
        &self,
        lane: &mut Lane<'a>,
        rng: &mut Rng,
        mut request: Request<'a>,
    ) -> Option<TrialResult> {
        let exe = self.exe;
        loop {
            let (at, params) = match request {
                Request::Done(result) => return Some(*result),
                Request::Run { at, params } => (at, params),
            };
            let split = exe.split(at.skill);
            let mut it = exe.interp(lane.scratch, rng).with_params(params);
            let answer = match split {
                None => it.run_skill(at.skill),
                Some(split) => {
                    let n_locals = exe.program().skills.get(at.skill).map_or(0, |s| s.n_locals);
                    it.enter_top_frame(n_locals);
                    let r = split_start(&mut it, split);
                    match resolve(&it, at.skill, split, params, r) {
                        Next::Wait(w) => {
                            lane.wait = Some(w);
                            return None;
                        }
                        Next::Outcome(r) => r,
                    }
                }
            };
            request = lane.machine.resume(answer, lane.scratch, rng, &mut ());
        }
    }
}

/// The network of parameter `param`.
fn net_of(params: StateParams<'_>, param: usize) -> Option<&Ctrnn> {
    params.nets.get(param).and_then(Option::as_ref)
}
