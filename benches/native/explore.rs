//! Native Rust baseline of the exploration experiment (paper experiment 1): world draw, skills, trial, reward.
//!
//! This is the contract the interpreted `examples/explore.fsa` must match bit
//! for bit on the same stream, so the draw order and every formula below are
//! part of it:
//!
//! - World, redrawn whole until accepted (at most 10,000 attempts, then the
//!   trial ends with `Fault`): `size_x, size_y = U(3.3, 5.0)`,
//!   `table_x = U(1.5, size_x - 1.1)`, `table_y = U(-size_y/2 + 1.1, size_y/2 - 1.1)`,
//!   `table_w, table_l = U(0.3, 1.2)`, `table_h = U(0.7, 0.8)`,
//!   `obj_x = U(table_x - table_w/2, table_x + table_w/2)`,
//!   `obj_y = U(table_y - table_l/2, table_y + table_l/2)`, `obj_z = table_h`,
//!   robot (0, 0, 0), `torso = U(0.012, 0.3)`, `seen = false`; rejected if the
//!   robot sees the object or the table centre. `U` is `fsac::rng::uniform`.
//! - `sees`: `b = atan2(py - ry, px - rx) - θ`, wrapped once into [−π, π];
//!   visible iff `|b| <= π/4` and `hypot(px - rx, py - ry) < 1.5`.
//! - NeuralNetwork (21 genes, wired `success`): input = slot `net` or 3 draws
//!   `random::<f64>()`; state = 6 draws; inputs must be finite and in [0, 1]
//!   (else `Fault`); 30 updates: `x[i] = σ(u[i])` for inputs, then for
//!   neuron `i` in 3..6, `a = b_i; a += W[i][j]·x[j]` for `j` in 0..6 (old x),
//!   `x'[i] = 1/(1 + exp(−a))`. Weights: genes 0..18 are rows 3..5 of W
//!   (row-major, 6 each), genes 18..21 the biases, each `−3 + 6·g` (a state
//!   holds these values in units).
//! - RobotMove (wired `success`, `failure`): empty slot → failure; target
//!   `x = 0 + 5·p0`, `y = −2.5 + 5·p1`, `θ = −π + 2π·p2`; failure if the
//!   centre is outside the room (inclusive) or the 0.5 × 0.5 robot box there
//!   overlaps the table or the 0.03 × 0.03 object box (inclusive); else teleport.
//! - ExitSuccess (exit `success`, wired `failure`): sees the object → `seen`,
//!   exit `success`; else failure.
//! - At most `max_transitions` skill executions; the next one would end the
//!   trial with `Timeout`. Reward 1 for exit `success`, else 0.

// Each bench and test that includes this file uses a different part of it.
#![allow(dead_code, unused_assignments)]

use fsac::evolve::{Ending, Problem, TrialOutcome};
use fsac::fsa::{Fsa, SkillId, SkillSig, Target};
use fsac::rng::{uniform, Rng};
use rand::Rng as _;
use std::f64::consts::PI;

/// World draws tried before a trial gives up with `Fault`.
pub const MAX_ATTEMPTS: u32 = 10_000;
const NN_GENES: usize = 21;
const SETTLE_STEPS: usize = 30;
const RANGE: f64 = 1.5;

/// The exploration problem on the native world.
pub struct Explore {
    pub max_transitions: u32,
    skills: Vec<SkillSig>,
    exits: Vec<String>,
    /// The rules a bred automaton must keep (`Problem::admissible`), if any:
    /// the research runner's `--properties`.
    screen: Option<Box<Screen>>,
}

/// What `Explore::with_screen` keeps: whether a bred automaton may stay.
type Screen = dyn Fn(&Fsa) -> bool + Sync;

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

impl Explore {
    pub fn new(max_transitions: u32) -> Explore {
        let skills = vec![
            SkillSig {
                id: SkillId(0),
                name: "NeuralNetwork".into(),
                params: vec![(
                    "brain".into(),
                    fsac::fsa::ParamKind::Ctrnn {
                        inputs: 3,
                        outputs: 3,
                        hidden: 0,
                        lo: -3.0,
                        hi: 3.0,
                    },
                )],
                wired: names(&["success"]),
                exits: vec![],
            },
            SkillSig {
                id: SkillId(1),
                name: "RobotMove".into(),
                params: vec![],
                wired: names(&["success", "failure"]),
                exits: vec![],
            },
            SkillSig {
                id: SkillId(2),
                name: "ExitSuccess".into(),
                params: vec![],
                wired: names(&["failure"]),
                exits: names(&["success"]),
            },
        ];
        Explore {
            max_transitions,
            skills,
            exits: names(&["success"]),
            screen: None,
        }
    }

    /// The same problem, whose search keeps only automata `screen` admits.
    #[allow(dead_code)]
    pub fn with_screen(mut self, screen: impl Fn(&Fsa) -> bool + Sync + 'static) -> Explore {
        self.screen = Some(Box::new(screen));
        self
    }
}

/// An axis-aligned box in the plane: centre and half extents.
#[derive(Clone, Copy, Debug)]
struct Aabb {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Aabb {
    fn centred(x: f64, y: f64, w: f64, l: f64) -> Aabb {
        Aabb {
            x0: x - w / 2.0,
            x1: x + w / 2.0,
            y0: y - l / 2.0,
            y1: y + l / 2.0,
        }
    }

    fn overlaps(&self, o: &Aabb) -> bool {
        self.x0 <= o.x1 && o.x0 <= self.x1 && self.y0 <= o.y1 && o.y0 <= self.y1
    }
}

/// One random environment.
#[derive(Clone, Debug)]
pub struct World {
    pub size_x: f64,
    pub size_y: f64,
    pub table_x: f64,
    pub table_y: f64,
    pub table_w: f64,
    pub table_l: f64,
    pub table_h: f64,
    pub obj_x: f64,
    pub obj_y: f64,
    pub obj_z: f64,
    pub robot: (f64, f64, f64),
    pub torso: f64,
    pub seen: bool,
}

/// Whether a robot at `(rx, ry, θ)` sees the point `(px, py)`.
pub fn sees(robot: (f64, f64, f64), px: f64, py: f64) -> bool {
    let (rx, ry, th) = robot;
    let dx = px - rx;
    let dy = py - ry;
    // The cheaper test first, as `std.geometry` does.
    let near = fsac::detmath::hypot(dx, dy) < RANGE;
    if !near {
        return false;
    }
    let mut b = fsac::detmath::atan2(dy, dx) - th;
    if b > PI {
        b -= 2.0 * PI;
    } else if b < -PI {
        b += 2.0 * PI;
    }
    b.abs() <= PI / 4.0
}

impl World {
    /// Draws a world, redrawing until accepted; `None` after [`MAX_ATTEMPTS`].
    pub fn draw(rng: &mut Rng) -> Option<World> {
        for _ in 0..MAX_ATTEMPTS {
            let size_x = uniform(rng, 3.3, 5.0);
            let size_y = uniform(rng, 3.3, 5.0);
            let table_x = uniform(rng, 1.5, size_x - 1.1);
            let table_y = uniform(rng, -size_y / 2.0 + 1.1, size_y / 2.0 - 1.1);
            let table_w = uniform(rng, 0.3, 1.2);
            let table_l = uniform(rng, 0.3, 1.2);
            let table_h = uniform(rng, 0.7, 0.8);
            let obj_x = uniform(rng, table_x - table_w / 2.0, table_x + table_w / 2.0);
            let obj_y = uniform(rng, table_y - table_l / 2.0, table_y + table_l / 2.0);
            let robot = (0.0, 0.0, 0.0);
            let torso = uniform(rng, 0.012, 0.3);
            if sees(robot, obj_x, obj_y) || sees(robot, table_x, table_y) {
                continue;
            }
            return Some(World {
                size_x,
                size_y,
                table_x,
                table_y,
                table_w,
                table_l,
                table_h,
                obj_x,
                obj_y,
                obj_z: table_h,
                robot,
                torso,
                seen: false,
            });
        }
        None
    }

    /// RobotMove: tries to teleport the robot to the pose `p` (each in [0, 1]) encodes.
    fn try_move(&mut self, p: &[f64; 3]) -> bool {
        let x = 0.0 + (5.0 - 0.0) * p[0];
        let y = -2.5 + (2.5 - -2.5) * p[1];
        let th = -PI + (PI - -PI) * p[2];
        let inside =
            0.0 <= x && x <= self.size_x && -self.size_y / 2.0 <= y && y <= self.size_y / 2.0;
        if !inside {
            return false;
        }
        let robot = Aabb::centred(x, y, 0.5, 0.5);
        let table = Aabb::centred(self.table_x, self.table_y, self.table_w, self.table_l);
        let object = Aabb::centred(self.obj_x, self.obj_y, 0.03, 0.03);
        if robot.overlaps(&table) || robot.overlaps(&object) {
            return false;
        }
        self.robot = (x, y, th);
        true
    }
}

/// fsac's own σ (its `exp` is the project's, `fsac::detmath`), so that the
/// native trials are fsac's to the bit.
use fsac::detmath::sigmoid;

/// Trials in flight in [`Explore::trials`], and settles run together.
const IN_FLIGHT: usize = 16;

/// A 3-input, 3-output, no-hidden recurrent net; `w[r]` is the row of neuron `3 + r`.
#[derive(Clone, Debug)]
struct Net {
    w: [[f64; 6]; 3],
    b: [f64; 3],
}

impl Net {
    /// From the state's weights in units (an evolved state holds `−3 + 6·g`).
    fn from_weights(values: &[f64]) -> Net {
        let mut w = [[0.0; 6]; 3];
        let mut b = [0.0; 3];
        for (r, row) in w.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = values[r * 6 + j];
            }
            b[r] = values[18 + r];
        }
        Net { w, b }
    }

    /// Randomises the state from `rng`, then settles for 30 updates on input `u`.
    fn settle(&self, u: &[f64; 3], rng: &mut Rng) -> Option<[f64; 3]> {
        let mut x = [0.0f64; 6];
        for v in x.iter_mut() {
            *v = rng.random::<f64>();
        }
        if u.iter().any(|v| !v.is_finite() || *v < 0.0 || *v > 1.0) {
            return None;
        }
        // The inputs are the same every update, so their sigmoids are computed once.
        let s = [sigmoid(u[0]), sigmoid(u[1]), sigmoid(u[2])];
        for _ in 0..SETTLE_STEPS {
            x[0] = s[0];
            x[1] = s[1];
            x[2] = s[2];
            let mut next = [0.0f64; 3];
            for (r, n) in next.iter_mut().enumerate() {
                let row = &self.w[r];
                let mut a = self.b[r];
                for j in 0..6 {
                    a += row[j] * x[j];
                }
                *n = sigmoid(a);
            }
            x[3] = next[0];
            x[4] = next[1];
            x[5] = next[2];
        }
        Some([x[3], x[4], x[5]])
    }
}

#[derive(Clone, Debug)]
enum Op {
    Net(Box<Net>, Target),
    Move {
        ok: Target,
        fail: Target,
    },
    Exit {
        fail: Target,
    },
    /// A state the native world cannot run (wrong skill or gene count).
    Broken,
}

/// An automaton ready for native trials.
pub struct Prepared {
    start: u32,
    ops: Vec<Op>,
}

impl Problem for Explore {
    type Prepared = Prepared;
    // Only the trials-per-second comparisons use this problem, never the
    // search, so it shares nothing between automata.
    type Start = ();

    fn start(&self, _rng: &mut Rng) {}

    fn trials_from(
        &self,
        p: &Prepared,
        _: &[()],
        streams: &mut [Rng],
        out: &mut Vec<TrialOutcome>,
    ) {
        self.trials(p, streams, out);
    }

    fn skills(&self) -> &[SkillSig] {
        &self.skills
    }

    fn exits(&self) -> &[String] {
        &self.exits
    }

    fn screens(&self) -> bool {
        self.screen.is_some()
    }

    fn admissible(&self, fsa: &Fsa) -> bool {
        self.screen.as_ref().is_none_or(|s| s(fsa))
    }

    fn prepare(&self, fsa: &Fsa) -> Prepared {
        let ops = fsa
            .states
            .iter()
            .map(|s| match (s.skill.0, s.next.as_slice()) {
                (0, &[next]) if s.values.len() == NN_GENES => {
                    Op::Net(Box::new(Net::from_weights(&s.values)), next)
                }
                (1, &[ok, fail]) => Op::Move { ok, fail },
                (2, &[fail]) => Op::Exit { fail },
                _ => Op::Broken,
            })
            .collect();
        Prepared {
            start: fsa.start,
            ops,
        }
    }

    fn trial(&self, p: &Prepared, rng: &mut Rng) -> TrialOutcome {
        let end = |ending: Ending, transitions: u32| TrialOutcome {
            reward: if ending == Ending::Exit(0) { 1.0 } else { 0.0 },
            ending,
            transitions,
            metrics: Default::default(),
        };
        let Some(mut world) = World::draw(rng) else {
            return end(Ending::Fault, 0);
        };
        let mut net: Option<[f64; 3]> = None;
        let mut state = p.start;
        let mut transitions = 0u32;
        loop {
            if transitions >= self.max_transitions {
                return end(Ending::Timeout, transitions);
            }
            transitions += 1;
            let Some(op) = p.ops.get(state as usize) else {
                return end(Ending::Fault, transitions);
            };
            let next = match op {
                Op::Net(n, next) => {
                    let input = match net {
                        Some(v) => v,
                        None => [
                            rng.random::<f64>(),
                            rng.random::<f64>(),
                            rng.random::<f64>(),
                        ],
                    };
                    match n.settle(&input, rng) {
                        Some(out) => net = Some(out),
                        None => return end(Ending::Fault, transitions),
                    }
                    *next
                }
                Op::Move { ok, fail } => match net {
                    Some(v) if world.try_move(&v) => *ok,
                    _ => *fail,
                },
                Op::Exit { fail } => {
                    if sees(world.robot, world.obj_x, world.obj_y) {
                        world.seen = true;
                        return end(Ending::Exit(0), transitions);
                    }
                    *fail
                }
                Op::Broken => return end(Ending::Fault, transitions),
            };
            match next {
                Target::State(i) => state = i,
                Target::Exit(e) => return end(Ending::Exit(e), transitions),
            }
        }
    }

    /// The same trials in lockstep, `IN_FLIGHT` at a time: each lane runs
    /// until a network state, the waiting settles run together
    /// (`settle_lanes`), and each lane goes on.
    fn trials(&self, p: &Prepared, streams: &mut [Rng], out: &mut Vec<TrialOutcome>) {
        out.clear();
        out.resize(streams.len(), Self::end(Ending::Fault, 0));
        let mut lanes: Vec<Option<Lane>> = (0..IN_FLIGHT).map(|_| None).collect();
        let mut next = 0;
        for lane in lanes.iter_mut() {
            self.refill(p, lane, &mut next, streams, out);
        }
        let (mut nets, mut inputs, mut states, mut results) = (
            Vec::new(),
            Vec::new(),
            Vec::new(),
            vec![[0.0; 3]; IN_FLIGHT],
        );
        loop {
            nets.clear();
            inputs.clear();
            states.clear();
            for lane in lanes.iter().flatten() {
                if let Some((op, u, x)) = &lane.wait {
                    if let Op::Net(n, _) = &p.ops[*op] {
                        nets.push(&**n);
                        inputs.push(*u);
                        states.push(*x);
                    }
                }
            }
            if nets.is_empty() {
                break;
            }
            settle_lanes(&nets, &inputs, &states, &mut results);
            let mut k = 0;
            for slot in lanes.iter_mut() {
                let Some(lane) = slot.as_mut() else { continue };
                let Some((op, _, _)) = lane.wait.take() else {
                    continue;
                };
                lane.net = Some(results[k]);
                k += 1;
                let target = match &p.ops[op] {
                    Op::Net(_, next) => *next,
                    _ => Target::Exit(u32::MAX),
                };
                let t = lane.trial;
                let ended = match Self::follow(lane, target) {
                    Some(end) => Some(end),
                    None => self.advance(p, lane, &mut streams[t]),
                };
                if let Some(end) = ended {
                    out[t] = end;
                    self.refill(p, slot, &mut next, streams, out);
                }
            }
        }
    }
}

/// The settles of up to `IN_FLIGHT` explorer networks at once, lane by lane
/// the operations of [`Net::settle`] in its order (the random state is
/// drawn, and the input checked, by the caller). Index loops over lanes
/// on purpose: fixed-size lane arrays are what the compiler vectorises.
/// Compiled for the widest vectors the CPU has, as fsac's own lanes are
/// (`pulp`), so that the two compare like with like.
fn settle_lanes(nets: &[&Net], inputs: &[[f64; 3]], states: &[[f64; 6]], out: &mut [[f64; 3]]) {
    struct Op<'a>(
        &'a [&'a Net],
        &'a [[f64; 3]],
        &'a [[f64; 6]],
        &'a mut [[f64; 3]],
    );
    impl pulp::WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _simd: S) {
            settle_lanes_here(self.0, self.1, self.2, self.3)
        }
    }
    pulp::Arch::new().dispatch(Op(nets, inputs, states, out));
}

#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn settle_lanes_here(
    nets: &[&Net],
    inputs: &[[f64; 3]],
    states: &[[f64; 6]],
    out: &mut [[f64; 3]],
) {
    type L = [f64; IN_FLIGHT];
    let m = nets.len();
    let (mut w, mut b) = ([[[0.0; IN_FLIGHT]; 6]; 3], [[0.0; IN_FLIGHT]; 3]);
    let (mut s, mut x): ([L; 3], [L; 6]) = ([[0.0; IN_FLIGHT]; 3], [[0.0; IN_FLIGHT]; 6]);
    for l in 0..m {
        for r in 0..3 {
            for j in 0..6 {
                w[r][j][l] = nets[l].w[r][j];
            }
            b[r][l] = nets[l].b[r];
        }
        for j in 0..3 {
            s[j][l] = inputs[l][j];
        }
        for j in 0..6 {
            x[j][l] = states[l][j];
        }
    }
    for sj in s.iter_mut() {
        for v in sj.iter_mut() {
            *v = sigmoid(*v);
        }
    }
    x[0] = s[0];
    x[1] = s[1];
    x[2] = s[2];
    // The input part of each sum is the same every step (the same
    // additions in the same order as the scalar sum).
    let mut pre = b;
    for (r, p) in pre.iter_mut().enumerate() {
        for j in 0..3 {
            for l in 0..IN_FLIGHT {
                p[l] += w[r][j][l] * x[j][l];
            }
        }
    }
    for _ in 0..SETTLE_STEPS {
        // All three rows' sums, then their σ as one array (fsac's
        // interleaved σ, as its own lanes use it).
        let mut z = [0.0f64; 3 * IN_FLIGHT];
        for (r, zr) in z.chunks_exact_mut(IN_FLIGHT).enumerate() {
            let mut a = pre[r];
            for j in 3..6 {
                for l in 0..IN_FLIGHT {
                    a[l] += w[r][j][l] * x[j][l];
                }
            }
            zr.copy_from_slice(&a);
        }
        fsac::detmath::sigmoid_array(&mut z);
        for (r, zr) in z.chunks_exact(IN_FLIGHT).enumerate() {
            x[3 + r].copy_from_slice(zr);
        }
    }
    for (l, o) in out.iter_mut().enumerate().take(m) {
        *o = [x[3][l], x[4][l], x[5][l]];
    }
}

/// One native trial in flight.
struct Lane {
    trial: usize,
    world: World,
    net: Option<[f64; 3]>,
    state: u32,
    transitions: u32,
    /// Waiting at a network state: (op index, input, drawn random state).
    wait: Option<(usize, [f64; 3], [f64; 6])>,
}

impl Explore {
    fn end(ending: Ending, transitions: u32) -> TrialOutcome {
        TrialOutcome {
            reward: if ending == Ending::Exit(0) { 1.0 } else { 0.0 },
            ending,
            transitions,
            metrics: Default::default(),
        }
    }

    /// Runs states until the lane waits at a network or its trial ends.
    fn advance(&self, p: &Prepared, lane: &mut Lane, rng: &mut Rng) -> Option<TrialOutcome> {
        loop {
            if lane.transitions >= self.max_transitions {
                return Some(Self::end(Ending::Timeout, lane.transitions));
            }
            lane.transitions += 1;
            let Some(op) = p.ops.get(lane.state as usize) else {
                return Some(Self::end(Ending::Fault, lane.transitions));
            };
            let next = match op {
                Op::Net(_, _) => {
                    let input = match lane.net {
                        Some(v) => v,
                        None => [
                            rng.random::<f64>(),
                            rng.random::<f64>(),
                            rng.random::<f64>(),
                        ],
                    };
                    let mut x = [0.0f64; 6];
                    for v in x.iter_mut() {
                        *v = rng.random::<f64>();
                    }
                    if input.iter().any(|v| !v.is_finite() || *v < 0.0 || *v > 1.0) {
                        return Some(Self::end(Ending::Fault, lane.transitions));
                    }
                    lane.wait = Some((lane.state as usize, input, x));
                    return None;
                }
                Op::Move { ok, fail } => match lane.net {
                    Some(v) if lane.world.try_move(&v) => *ok,
                    _ => *fail,
                },
                Op::Exit { fail } => {
                    if sees(lane.world.robot, lane.world.obj_x, lane.world.obj_y) {
                        lane.world.seen = true;
                        return Some(Self::end(Ending::Exit(0), lane.transitions));
                    }
                    *fail
                }
                Op::Broken => return Some(Self::end(Ending::Fault, lane.transitions)),
            };
            if let Some(end) = Self::follow(lane, next) {
                return Some(end);
            }
        }
    }

    fn follow(lane: &mut Lane, next: Target) -> Option<TrialOutcome> {
        match next {
            Target::State(i) => {
                lane.state = i;
                None
            }
            Target::Exit(e) => Some(Self::end(Ending::Exit(e), lane.transitions)),
        }
    }

    /// Starts trials on a lane until one waits at a network (or none is left).
    fn refill(
        &self,
        p: &Prepared,
        lane: &mut Option<Lane>,
        next: &mut usize,
        streams: &mut [Rng],
        out: &mut [TrialOutcome],
    ) {
        while *next < streams.len() {
            let t = *next;
            *next += 1;
            let rng = &mut streams[t];
            let Some(world) = World::draw(rng) else {
                out[t] = Self::end(Ending::Fault, 0);
                continue;
            };
            let mut l = Lane {
                trial: t,
                world,
                net: None,
                state: p.start,
                transitions: 0,
                wait: None,
            };
            match self.advance(p, &mut l, rng) {
                Some(end) => out[t] = end,
                None => {
                    *lane = Some(l);
                    return;
                }
            }
        }
        *lane = None;
    }
}

/// An automaton shaped like the paper's Figure 2 (genes from `rng`):
/// NN_17 → NN_54 → RM_88; RM_88 success → ES_57, failure → NN_52;
/// ES_57 failure → NN_52; NN_52 → RM_88. Used by the speed benchmark.
pub fn figure2(rng: &mut Rng) -> Fsa {
    use fsac::fsa::{SkillId, State};
    // Weights in units, mapped from U(0,1) genes as the search maps them.
    let mut genes = || {
        (0..NN_GENES)
            .map(|_| -3.0 + rng.random::<f64>() * (3.0 - -3.0))
            .collect::<Vec<_>>()
    };
    let st = |number, skill, values, next: Vec<u32>| State {
        number,
        skill: SkillId(skill),
        values,
        next: next.into_iter().map(Target::State).collect(),
        name: None,
    };
    // Indices: 0 NN_17, 1 NN_52, 2 NN_54, 3 ES_57, 4 RM_88 (ascending numbers).
    Fsa {
        name: "Figure2".into(),
        exits: names(&["success"]),
        start: 0,
        states: vec![
            st(17, 0, genes(), vec![2]),
            st(52, 0, genes(), vec![4]),
            st(54, 0, genes(), vec![4]),
            st(57, 2, vec![], vec![1]),
            st(88, 1, vec![], vec![3, 1]),
        ],
    }
}

/// A genome saved as JSON, bare or as the research runner's
/// `{"result": ..., "genome": ...}`, checked against the explore skills.
pub fn read_genome(path: &str, problem: &Explore) -> fsac::evolve::Genome {
    use fsac::evolve::{Genome, GenomeData, Shape};
    let text = std::fs::read_to_string(path).expect("genome file");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let data: GenomeData =
        serde_json::from_value(v.get("genome").cloned().unwrap_or(v)).expect("genome json");
    let genome = Genome::from_data(&data).expect("genome");
    genome
        .check(&Shape::from_skills(problem.skills()), true)
        .expect("genome fits the explore skills");
    genome
}
