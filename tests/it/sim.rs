//! Interpreter, network, executor and statistics on hand-built IR.
//!
//! The IR here is written by hand (the checker's lowering is developed in
//! parallel): a coin world whose success rate is known, tiny networks with
//! hand-computed outputs, faulting bodies, and the exploration world of the
//! paper (the shape of `examples/pr2/*.fsa`) with the Figure 2 automaton.
//! Every trial run through `run_trial` here runs twice, walking the IR tree
//! (the reference executor) and as the compiled closures users run (after
//! inlining), and the two must agree exactly.

use fsac::check::ir::*;
use fsac::diag::Code;
use fsac::evolve::{wilson, Ending, Problem, Tally, Z95};
use fsac::fsa::ParamKind;
use fsac::fsa::{Fsa, SkillId, State, Target};
use fsac::rng::Rng;
use fsac::sim::ctrnn::{sigmoid, Ctrnn};
use fsac::sim::{Executable, PreparedFsa, RunOptions, Scratch, Simulation, Trace, TrialResult};
use fsac::source::{SourceId, Span};
use rand::{Rng as _, SeedableRng};
use std::f64::consts::PI;

/// One trial of `fsa`, run by walking the tree of `program` and again by
/// its compiled closures from the same stream: the results, traces and the
/// streams' positions after the trial must be identical.
fn run_trial(
    program: &Program,
    fsa: &Fsa,
    options: RunOptions,
    rng: &mut Rng,
    trace: Option<&mut Trace>,
) -> TrialResult {
    let tree = Executable::walking_the_tree(program.clone());
    let mut rng2 = rng.clone();
    let mut trace = trace;
    let mut trace2 = Trace::default();
    let traced = trace.is_some();
    let a = PreparedFsa::new(&tree, fsa, options).run_trial(
        &tree,
        rng,
        &mut Scratch::new(),
        trace.as_deref_mut(),
    );
    // As users run it: inlined and compiled.
    let b = crate::support::run_trial(
        program,
        fsa,
        options,
        &mut rng2,
        traced.then_some(&mut trace2),
    );
    assert_eq!(a, b, "tree walk and compiled closures differ");
    assert_eq!(
        *rng, rng2,
        "tree walk and compiled closures drew differently"
    );
    if let Some(t) = trace {
        assert_eq!(
            *t, trace2,
            "tree walk and compiled closures traced differently"
        );
    }
    a
}

// ---- a tiny IR builder ----

fn sp(n: u32) -> Span {
    Span {
        source: SourceId(0),
        start: n,
        end: n + 1,
    }
}

fn ex(kind: ExprKind, width: u32) -> Expr {
    Expr {
        kind,
        width,
        span: Span::DETACHED,
    }
}

fn at(mut e: Expr, n: u32) -> Expr {
    e.span = sp(n);
    e
}

fn num(v: f64) -> Expr {
    ex(ExprKind::Const(vec![v]), 1)
}

fn consts(v: &[f64]) -> Expr {
    ex(ExprKind::Const(v.to_vec()), v.len() as u32)
}

fn load(base: Base, offset: u32, width: u32) -> Expr {
    ex(ExprKind::Load { base, offset }, width)
}

fn w(o: u32) -> Expr {
    load(Base::World, o, 1)
}

fn l(o: u32) -> Expr {
    load(Base::Local, o, 1)
}

fn bin(op: BinOp, a: Expr, b: Expr) -> Expr {
    ex(
        ExprKind::Binary {
            op,
            lhs: Box::new(a),
            rhs: Box::new(b),
        },
        1,
    )
}

fn add(a: Expr, b: Expr) -> Expr {
    bin(BinOp::Add, a, b)
}
fn sub(a: Expr, b: Expr) -> Expr {
    bin(BinOp::Sub, a, b)
}
fn mul(a: Expr, b: Expr) -> Expr {
    bin(BinOp::Mul, a, b)
}
fn div(a: Expr, b: Expr) -> Expr {
    bin(BinOp::Div, a, b)
}
fn le(a: Expr, b: Expr) -> Expr {
    bin(BinOp::Le, a, b)
}
fn and(a: Expr, b: Expr) -> Expr {
    bin(BinOp::And, a, b)
}
fn or(a: Expr, b: Expr) -> Expr {
    bin(BinOp::Or, a, b)
}

fn builtin(func: Builtin, args: Vec<Expr>) -> Expr {
    ex(ExprKind::Builtin { func, args }, 1)
}

fn uniform(lo: Expr, hi: Expr) -> Expr {
    builtin(Builtin::Uniform, vec![lo, hi])
}

fn outcome(id: u32) -> Expr {
    ex(ExprKind::Outcome(OutcomeId(id)), 1)
}

fn block(stmts: Vec<Stmt>, tail: Option<Expr>) -> Block {
    Block {
        stmts,
        tail: tail.map(Box::new),
        span: Span::DETACHED,
    }
}

fn if_(cond: Expr, then_block: Block, else_block: Option<Block>, width: u32) -> Expr {
    ex(
        ExprKind::If {
            cond: Box::new(cond),
            then_block,
            else_block,
        },
        width,
    )
}

fn store_w(offset: u32, value: Expr) -> Stmt {
    Stmt::Store {
        base: Base::World,
        offset,
        index: Vec::new(),
        value,
        span: Span::DETACHED,
    }
}

fn skill(
    name: &str,
    wired: &[u32],
    exits: &[u32],
    n_locals: u32,
    params: Vec<Param>,
    body: Block,
) -> Skill {
    Skill {
        name: name.into(),
        params,
        wired: wired.iter().map(|&o| OutcomeId(o)).collect(),
        exits: exits.iter().map(|&o| OutcomeId(o)).collect(),
        reads: vec![],
        writes: vec![],
        n_locals,
        body: SkillImpl::Body(body),
        span: Span::DETACHED,
    }
}

fn empty_world() -> World {
    World {
        name: "Empty".into(),
        width: 0,
        layout: vec![],
        init: block(vec![], None),
        n_locals: 0,
        rejects: vec![],
        span: Span::DETACHED,
    }
}

/// Outcomes shared by the small programs: 0 success, 1 failure, 2 again, 3 timeout, 4 fault.
fn outcomes() -> Vec<String> {
    ["success", "failure", "again", "timeout", "fault"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

fn program(world: World, skills: Vec<Skill>) -> Program {
    Program {
        world,
        slots: vec![],
        fns: vec![],
        skills,
        rewards: vec![],
        models: vec![],
        automata: vec![],
        outcomes: outcomes(),
    }
}

fn state(skill: u32, values: Vec<f64>, next: Vec<Target>) -> State {
    State {
        number: skill,
        skill: SkillId(skill),
        values,
        next,
        name: None,
    }
}

fn one_state_fsa(skill: u32, next: Vec<Target>, exits: &[&str]) -> Fsa {
    Fsa {
        name: "T".into(),
        exits: exits.iter().map(|s| s.to_string()).collect(),
        start: 0,
        states: vec![state(skill, vec![], next)],
    }
}

fn rng(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

fn opts(limit: u32) -> RunOptions {
    RunOptions {
        limit,
        reward: None,
    }
}

// ---- success rates, exits, timeouts ----

/// `if uniform(0, 1) < 0.3 { exit success } else { exit failure }`.
fn coin_program() -> Program {
    let body = block(
        vec![],
        Some(if_(
            bin(BinOp::Lt, uniform(num(0.0), num(1.0)), num(0.3)),
            block(vec![], Some(outcome(0))),
            Some(block(vec![], Some(outcome(1)))),
            1,
        )),
    );
    program(
        empty_world(),
        vec![skill("Coin", &[], &[0, 1], 0, vec![], body)],
    )
}

#[test]
fn coin_success_rate_is_the_chance() {
    let p = coin_program();
    let exits = vec!["success".to_string(), "failure".to_string()];
    let sim = Simulation::new(p, &[SkillId(0)], None, 10).unwrap();
    assert_eq!(sim.exits(), &exits[..]);
    assert_eq!(sim.skills()[0].exits, exits);
    let fsa = one_state_fsa(0, vec![], &["success", "failure"]);
    let stats = sim.evaluate(&fsa, 20_000, 1);
    assert_eq!(stats.trials, 20_000);
    assert_eq!(stats.successes + stats.failures, 20_000);
    assert_eq!(stats.timeouts + stats.faults, 0);
    assert!(
        (stats.success_rate - 0.3).abs() < 0.015,
        "rate {}",
        stats.success_rate
    );
    assert!(stats.success_ci95[0] < 0.3 && 0.3 < stats.success_ci95[1]);
    assert_eq!(stats.mean_transitions, 1.0);
    assert_eq!(stats.mean_reward, stats.success_rate);
    assert_eq!(stats.exits[1].count, stats.failures);
}

#[test]
fn a_loop_times_out_at_the_limit() {
    // `again` is wired back to the same state.
    let p = program(
        empty_world(),
        vec![skill(
            "Spin",
            &[2],
            &[],
            0,
            vec![],
            block(vec![], Some(outcome(2))),
        )],
    );
    let fsa = one_state_fsa(0, vec![Target::State(0)], &["success"]);
    for limit in [0, 1, 7] {
        let r = run_trial(&p, &fsa, opts(limit), &mut rng(3), None);
        assert_eq!(r.outcome.ending, Ending::Timeout);
        assert_eq!(r.outcome.transitions, limit);
        assert_eq!(r.outcome.reward, 0.0);
    }
    let sim = Simulation::new(p, &[SkillId(0)], None, 5).unwrap();
    let stats = sim.evaluate(&fsa, 10, 3);
    assert_eq!(stats.timeouts, 10);
    assert_eq!(stats.mean_transitions, 5.0);
}

#[test]
fn a_wired_outcome_may_end_the_automaton() {
    let p = program(
        empty_world(),
        vec![skill(
            "Once",
            &[1],
            &[],
            0,
            vec![],
            block(vec![], Some(outcome(1))),
        )],
    );
    let fsa = one_state_fsa(0, vec![Target::Exit(1)], &["success", "failure"]);
    let r = run_trial(&p, &fsa, opts(3), &mut rng(0), None);
    assert_eq!(r.outcome.ending, Ending::Exit(1));
    assert_eq!(r.outcome.transitions, 1);
}

// ---- the network ----

/// A network from genes mapped onto `lo..hi`, as an evolved state holds it.
fn net_from_genes(i: usize, o: usize, h: usize, lo: f64, hi: f64, genes: &[f64]) -> Option<Ctrnn> {
    let kind = fsac::fsa::ParamKind::Ctrnn {
        inputs: i as u32,
        outputs: o as u32,
        hidden: h as u32,
        lo,
        hi,
    };
    Ctrnn::from_weights(i, o, h, &kind.decode(genes))
}

#[test]
fn ctrnn_one_input_one_output_by_hand() {
    // N = 2; genes: W_10, W_11, b_1 mapped onto [-1, 1].
    let genes = [0.75, 0.25, 0.6];
    let net = net_from_genes(1, 1, 0, -1.0, 1.0, &genes).unwrap();
    assert_eq!(Ctrnn::n_genes(1, 1, 0), 3);
    let (w10, w11, b1) = (0.5, -0.5, -1.0 + 0.6 * 2.0);
    assert_eq!(
        (net.weight(1, 0), net.weight(1, 1), net.bias(1)),
        (w10, w11, b1)
    );
    let u = 0.4;
    let mut r = rng(9);
    let mut twin = r.clone();
    let out = net.settle_vec(&[u], 2, &mut r).unwrap();
    // The state is randomised first: x0, x1 from the stream.
    let _x0: f64 = twin.random();
    let x1: f64 = twin.random();
    let s = sigmoid(u);
    let step1 = sigmoid(b1 + w10 * s + w11 * x1);
    let step2 = sigmoid(b1 + w10 * s + w11 * step1);
    assert_eq!(out, vec![step2]);
    // Both streams are at the same place afterwards: exactly 2 draws were made.
    assert_eq!(r.random::<u64>(), twin.random::<u64>());
}

/// The equations of `original-system.md` §4 written out plainly: the
/// network must give these bits (a native baseline does the same).
#[allow(clippy::needless_range_loop)] // indices mirror the equations
fn reference_settle(
    i: usize,
    o: usize,
    h: usize,
    genes: &[f64],
    u: &[f64],
    steps: u32,
    r: &mut Rng,
) -> Vec<f64> {
    let n = i + o + h;
    let map = |g: f64| -3.0 + (3.0 - -3.0) * g;
    let wt = |a: usize, j: usize| map(genes[(a - i) * n + j]);
    let b = |a: usize| map(genes[(n - i) * n + (a - i)]);
    let mut x: Vec<f64> = (0..n).map(|_| r.random::<f64>()).collect();
    for _ in 0..steps {
        for k in 0..i {
            x[k] = sigmoid(u[k]);
        }
        let old = x.clone();
        for a in i..n {
            let mut acc = b(a);
            for (j, xj) in old.iter().enumerate() {
                acc += wt(a, j) * xj;
            }
            x[a] = sigmoid(acc);
        }
    }
    x[i..i + o].to_vec()
}

#[test]
fn ctrnn_matches_the_plain_equations_bit_for_bit() {
    let mut g = rng(42);
    for &(i, o, h) in &[(3, 3, 0), (2, 2, 2), (4, 4, 3), (1, 1, 0)] {
        for _ in 0..20 {
            let genes: Vec<f64> = (0..Ctrnn::n_genes(i, o, h))
                .map(|_| g.random::<f64>())
                .collect();
            let u: Vec<f64> = (0..i).map(|_| g.random::<f64>()).collect();
            let net = net_from_genes(i, o, h, -3.0, 3.0, &genes).unwrap();
            let seed = g.random::<u64>();
            let got = net.settle_vec(&u, 30, &mut rng(seed)).unwrap();
            let want = reference_settle(i, o, h, &genes, &u, 30, &mut rng(seed));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{i}/{o}/{h}");
        }
    }
}

/// The lockstep kernel (`LaneSettle`) against the plain equations, lane by
/// lane: shapes with an odd and an even number of updated rows (the σ runs
/// two rows at a time), partly filled batches, zero and few steps, and
/// lanes loaded again with the network they hold or with another.
#[test]
fn lane_settles_match_the_plain_equations_bit_for_bit() {
    use fsac::sim::ctrnn::{LaneSettle, LANES};
    let mut g = rng(43);
    let mut lanes = LaneSettle::default();
    for &(i, o, h) in &[(3, 3, 0), (1, 1, 0), (2, 2, 1), (6, 4, 3), (4, 1, 4)] {
        for (filled, steps) in [(LANES, 30), (1, 30), (7, 1), (LANES, 0), (5, 11)] {
            let cases: Vec<(Vec<f64>, Vec<f64>, u64)> = (0..filled)
                .map(|_| {
                    let genes = (0..Ctrnn::n_genes(i, o, h)).map(|_| g.random()).collect();
                    let u = (0..i).map(|_| g.random()).collect();
                    (genes, u, g.random())
                })
                .collect();
            let nets: Vec<Ctrnn> = cases
                .iter()
                .map(|(genes, _, _)| net_from_genes(i, o, h, -3.0, 3.0, genes).unwrap())
                .collect();
            // Twice: the second time with the lanes in the other order, so
            // that a lane keeps the network it held or is given another.
            for round in 0..2 {
                let order: Vec<usize> = match round {
                    0 => (0..filled).collect(),
                    _ => (0..filled).rev().collect(),
                };
                lanes.begin(i + o + h, i, o);
                let mut streams: Vec<Rng> =
                    order.iter().map(|&c| rng(cases[c].2 + round)).collect();
                for (l, (&c, r)) in order.iter().zip(&mut streams).enumerate() {
                    assert!(lanes.load(l, &nets[c], &cases[c].1, r));
                }
                lanes.run(steps);
                for (l, &c) in order.iter().enumerate() {
                    let (genes, u, seed) = &cases[c];
                    let mut r = rng(*seed + round);
                    let want = reference_settle(i, o, h, genes, u, steps, &mut r);
                    let got: Vec<f64> = lanes.output(l).collect();
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "{i}/{o}/{h}, lane {l}, {steps} steps, round {round}"
                    );
                    // The same draws: both streams are at the same place.
                    assert_eq!(streams[l].random::<u64>(), r.random::<u64>());
                }
            }
        }
    }
}

#[test]
fn ctrnn_rejects_inputs_outside_the_unit_interval() {
    let net = net_from_genes(1, 1, 0, -1.0, 1.0, &[0.5; 3]).unwrap();
    for bad in [-0.1, 1.5, f64::NAN, f64::INFINITY] {
        assert!(net.settle_vec(&[bad], 3, &mut rng(0)).is_err());
    }
    assert!(net.settle_vec(&[1.0], 3, &mut rng(0)).is_ok());
    assert!(net_from_genes(1, 1, 0, -1.0, 1.0, &[0.5; 4]).is_none());
}

/// A skill with one network parameter that settles on `input` and exits `success`.
fn net_skill(input: Expr) -> Skill {
    let settle = ex(
        ExprKind::Settle {
            param: 0,
            input: Box::new(input),
            steps: Box::new(num(4.0)),
        },
        1,
    );
    skill(
        "Net",
        &[],
        &[0],
        0,
        vec![Param {
            name: "brain".into(),
            kind: ParamKind::Ctrnn {
                inputs: 1,
                outputs: 1,
                hidden: 0,
                lo: -1.0,
                hi: 1.0,
            },
            offset: 0,
        }],
        block(vec![Stmt::Expr(settle)], Some(outcome(0))),
    )
}

#[test]
fn network_input_out_of_range_is_a_fault_with_span() {
    let p = program(empty_world(), vec![net_skill(at(consts(&[2.0]), 40))]);
    let mut fsa = one_state_fsa(0, vec![], &["success"]);
    fsa.states[0].values = vec![0.0; 3];
    let r = run_trial(&p, &fsa, opts(5), &mut rng(0), None);
    assert_eq!(r.outcome.ending, Ending::Fault);
    let f = r.fault.unwrap();
    assert_eq!(f.code, Code::NetworkInputOutOfRange);
    assert_eq!(f.span, sp(40));

    let ok = program(empty_world(), vec![net_skill(consts(&[0.5]))]);
    let r = run_trial(&ok, &fsa, opts(5), &mut rng(0), None);
    assert_eq!(r.outcome.ending, Ending::Exit(0));
}

// ---- faults ----

fn fault_of(body: Block, n_locals: u32) -> fsac::sim::Fault {
    let p = program(
        empty_world(),
        vec![skill("F", &[], &[0], n_locals, vec![], body)],
    );
    let fsa = one_state_fsa(0, vec![], &["success"]);
    let walked = run_trial(&p, &fsa, opts(5), &mut Simulation::test_stream(1, 0), None);
    let sim = Simulation::new(p, &[SkillId(0)], None, 5).unwrap();
    let stats = sim.evaluate(&fsa, 3, 1);
    assert_eq!(stats.faults, 3);
    assert_eq!(stats.first_fault_trial, Some(0));
    let first = sim.first_fault(&fsa, &stats, 1);
    assert_eq!(walked.fault, first);
    first.unwrap()
}

#[test]
fn index_out_of_range_is_a_fault() {
    let v = consts(&[1.0, 2.0, 3.0]);
    let idx = ex(
        ExprKind::Index {
            expr: Box::new(v),
            index: Box::new(at(num(3.0), 7)),
        },
        1,
    );
    let f = fault_of(block(vec![Stmt::Expr(idx)], Some(outcome(0))), 0);
    assert_eq!(f.code, Code::IndexOutOfRange);
    assert_eq!(f.span, sp(7));

    // A store with a computed index: `v[-1] = 0`.
    let store = Stmt::Store {
        base: Base::Local,
        offset: 0,
        index: vec![fsac::check::ir::IndexStep {
            index: at(num(-1.0), 9),
            len: 3,
            stride: 1,
        }],
        value: num(0.0),
        span: sp(8),
    };
    let f = fault_of(block(vec![store], Some(outcome(0))), 3);
    assert_eq!(f.code, Code::IndexOutOfRange);
    assert_eq!(f.span, sp(9));
}

#[test]
fn non_finite_world_store_and_division_by_zero_are_faults() {
    let mut world = empty_world();
    world.width = 1;
    world.layout = vec![FieldLayout {
        name: "x".into(),
        ty: "real".into(),
        offset: 0,
        width: 1,
        shape: ValueShape::real(),
    }];
    let ln0 = builtin(Builtin::Ln, vec![num(0.0)]);
    let body = block(
        vec![Stmt::Store {
            base: Base::World,
            offset: 0,
            index: Vec::new(),
            value: ln0,
            span: sp(11),
        }],
        Some(outcome(0)),
    );
    let p = program(world, vec![skill("F", &[], &[0], 0, vec![], body)]);
    let r = run_trial(
        &p,
        &one_state_fsa(0, vec![], &["success"]),
        opts(5),
        &mut rng(0),
        None,
    );
    let f = r.fault.unwrap();
    assert_eq!((f.code, f.span), (Code::NonFiniteValue, sp(11)));
    assert!(f.message.contains("`x`"), "{}", f.message);

    let q = at(bin(BinOp::IntDiv, num(7.0), num(0.0)), 12);
    let f = fault_of(block(vec![Stmt::Expr(q)], Some(outcome(0))), 0);
    assert_eq!((f.code, f.span), (Code::DivisionByZero, sp(12)));
}

#[test]
fn integer_division_truncates_and_remainder_keeps_the_sign() {
    let p = program(empty_world(), vec![]);
    let mut s = Scratch::new();
    s.reset(&p);
    let mut r = rng(0);
    let exe = Executable::walking_the_tree(p.clone());
    let mut it = exe.interp(&mut s, &mut r);
    let e = ex(
        ExprKind::Pack(vec![
            bin(BinOp::IntDiv, num(-7.0), num(2.0)),
            bin(BinOp::Rem, num(-7.0), num(2.0)),
            builtin(Builtin::Clamp, vec![num(5.0), num(0.0), num(1.0)]),
            bin(BinOp::Eq, consts(&[1.0, 2.0]), consts(&[1.0, 2.0])),
        ]),
        4,
    );
    // The Eq above has width-2 operands, compared whole.
    assert_eq!(it.eval_expr(&e, 0).unwrap(), vec![-3.0, -1.0, 1.0, 1.0]);
}

#[test]
fn a_reject_that_always_holds_exhausts_the_draws() {
    let mut world = empty_world();
    world.rejects = vec![at(num(0.0), 20), at(num(1.0), 21)];
    let p = program(
        world,
        vec![skill(
            "S",
            &[],
            &[0],
            0,
            vec![],
            block(vec![], Some(outcome(0))),
        )],
    );
    let r = run_trial(
        &p,
        &one_state_fsa(0, vec![], &["success"]),
        opts(5),
        &mut rng(0),
        None,
    );
    assert_eq!(r.outcome.ending, Ending::Fault);
    assert_eq!(r.outcome.transitions, 0);
    let f = r.fault.unwrap();
    assert_eq!((f.code, f.span), (Code::RejectExhausted, sp(21)));
    assert_eq!(f.to_diagnostic().code.as_str(), "E0601");
}

#[test]
fn an_automaton_that_does_not_fit_faults_every_trial() {
    let p = coin_program();
    let mut fsa = one_state_fsa(0, vec![], &["success", "failure"]);
    fsa.states[0].values = vec![0.5]; // Coin takes no values
    let exe = Executable::new(p);
    let prepared = PreparedFsa::new(&exe, &fsa, opts(3));
    assert_eq!(prepared.invalid().unwrap().code, Code::AutomatonMismatch);
    let r = prepared.run_trial(&exe, &mut rng(0), &mut Scratch::new(), None);
    assert_eq!(r.outcome.ending, Ending::Fault);
    fsa.states[0].values.clear();
    fsa.states[0].skill = SkillId(5);
    assert!(PreparedFsa::new(&exe, &fsa, opts(3)).invalid().is_some());
}

#[test]
fn an_exit_outside_the_ending_list_is_a_fault_and_faulting_steps_are_traced() {
    // Coin exits with success or failure; the automaton's exits are only success.
    let exe = Executable::new(coin_program());
    let fsa = one_state_fsa(0, vec![], &["success"]);
    let exits = vec!["success".to_string()];
    let prepared = PreparedFsa::new(&exe, &fsa, opts(3));
    let mut scratch = Scratch::new();
    let mut stats = Tally::new(&exits);
    for t in 0..200 {
        let r = prepared.run_trial(&exe, &mut rng(t), &mut scratch, None);
        match r.outcome.ending {
            Ending::Exit(0) => assert!(r.fault.is_none()),
            Ending::Fault => assert_eq!(r.fault.as_ref().unwrap().code, Code::AutomatonMismatch),
            e => panic!("unexpected {e:?}"),
        }
        stats.add(&r.outcome);
    }
    let s = stats.finish();
    assert_eq!(s.successes + s.failures + s.timeouts + s.faults, 200);
    assert!(s.successes > 0 && s.faults > 0);

    let bad = program(empty_world(), vec![net_skill(consts(&[2.0]))]);
    let mut f = one_state_fsa(0, vec![], &["success"]);
    f.states[0].values = vec![0.0; 3];
    let mut trace = Trace::default();
    let r = run_trial(&bad, &f, opts(5), &mut rng(0), Some(&mut trace));
    assert_eq!(trace.steps.len(), 1);
    assert_eq!(trace.steps[0].outcome, "fault");
    assert_eq!(trace.ending, "fault");
    assert_eq!(trace.fault, r.fault);
}

#[test]
fn wilson_interval_known_values() {
    let (lo, hi) = wilson(5, 10, Z95);
    assert!(
        (lo - 0.2366).abs() < 1e-4 && (hi - 0.7634).abs() < 1e-4,
        "{lo} {hi}"
    );
    let (lo, hi) = wilson(0, 10, Z95);
    assert!(lo == 0.0 && (hi - 0.2775).abs() < 1e-4, "{lo} {hi}");
    assert_eq!(wilson(0, 0, Z95), (0.0, 1.0));
    let stats = Tally::new(&["success".to_string()]).finish();
    assert_eq!(stats.trials, 0);
    assert!(serde_json::to_string(&stats)
        .unwrap()
        .contains("success_ci95"));
}

// ---- the exploration world (shape of examples/pr2) ----

// World layout: 0 size_x, 1 size_y, 2..8 table (x y z w l h), 8..14 object,
// 14..17 robot (x y theta), 17 torso, 18 seen.
const TX: u32 = 2;
const OX: u32 = 8;
const ROBOT: u32 = 14;
const SEEN: u32 = 18;

/// `sees(rx, ry, rt, px, py)`: the view-cone test of `std.geometry` with the
/// robot's 90° cone and 1.5 m range; locals 0..5 are the arguments, 5 is b.
fn sees_fn() -> Function {
    let (rx, ry, rt, px, py, b) = (l(0), l(1), l(2), l(3), l(4), 5);
    let bearing = sub(
        builtin(
            Builtin::Atan2,
            vec![sub(py.clone(), ry.clone()), sub(px.clone(), rx.clone())],
        ),
        rt,
    );
    let wrap = if_(
        bin(BinOp::Gt, l(b), num(PI)),
        block(
            vec![Stmt::Let {
                offset: b,
                value: sub(l(b), num(2.0 * PI)),
            }],
            None,
        ),
        Some(block(
            vec![Stmt::Expr(if_(
                bin(BinOp::Lt, l(b), num(-PI)),
                block(
                    vec![Stmt::Let {
                        offset: b,
                        value: add(l(b), num(2.0 * PI)),
                    }],
                    None,
                ),
                None,
                0,
            ))],
            None,
        )),
        0,
    );
    let visible = and(
        le(builtin(Builtin::Abs, vec![l(b)]), num(PI / 4.0)),
        bin(
            BinOp::Lt,
            builtin(Builtin::Hypot, vec![sub(px, rx), sub(py, ry)]),
            num(1.5),
        ),
    );
    Function {
        name: "sees".into(),
        params_width: 5,
        n_locals: 6,
        body: block(
            vec![
                Stmt::Let {
                    offset: b,
                    value: bearing,
                },
                Stmt::Expr(wrap),
            ],
            Some(visible),
        ),
        span: Span::DETACHED,
    }
}

fn sees_robot(x: Expr, y: Expr) -> Expr {
    ex(
        ExprKind::Call {
            func: FnId(0),
            args: vec![load(Base::World, ROBOT, 3), x, y],
        },
        1,
    )
}

fn room_world() -> World {
    let half = |e: Expr| div(e, num(2.0));
    let init = vec![
        store_w(0, uniform(num(3.3), num(5.0))),
        store_w(1, uniform(num(3.3), num(5.0))),
        store_w(2, uniform(num(1.5), sub(w(0), num(1.1)))),
        store_w(
            3,
            uniform(
                add(
                    ex(
                        ExprKind::Unary {
                            op: UnOp::Neg,
                            expr: Box::new(half(w(1))),
                        },
                        1,
                    ),
                    num(1.1),
                ),
                sub(half(w(1)), num(1.1)),
            ),
        ),
        store_w(4, num(0.0)),
        store_w(5, uniform(num(0.3), num(1.2))),
        store_w(6, uniform(num(0.3), num(1.2))),
        store_w(7, uniform(num(0.7), num(0.8))),
        store_w(8, uniform(sub(w(2), half(w(5))), add(w(2), half(w(5))))),
        store_w(9, uniform(sub(w(3), half(w(6))), add(w(3), half(w(6))))),
        store_w(10, w(7)),
        store_w(11, consts(&[0.03, 0.03, 0.015])),
        store_w(ROBOT, consts(&[0.0, 0.0, 0.0])),
        store_w(17, uniform(num(0.012), num(0.3))),
        store_w(SEEN, num(0.0)),
    ];
    let names = [
        "size_x",
        "size_y",
        "table.x",
        "table.y",
        "table.z",
        "table.w",
        "table.l",
        "table.h",
        "object.x",
        "object.y",
        "object.z",
        "object.w",
        "object.l",
        "object.h",
        "robot.x",
        "robot.y",
        "robot.theta",
        "torso",
        "seen",
    ];
    World {
        name: "Room".into(),
        width: 19,
        layout: names
            .iter()
            .enumerate()
            .map(|(i, n)| FieldLayout {
                name: n.to_string(),
                ty: "real".into(),
                offset: i as u32,
                width: 1,
                shape: ValueShape::real(),
            })
            .collect(),
        init: block(init, None),
        n_locals: 0,
        rejects: vec![or(
            sees_robot(w(OX), w(OX + 1)),
            sees_robot(w(TX), w(TX + 1)),
        )],
        span: Span::DETACHED,
    }
}

/// Footprints overlap (inclusive): robot box 0.5 × 0.5 at (gx, gy) against a
/// world box whose x is at `b` (then y z w l).
fn overlaps_robot(gx: Expr, gy: Expr, b: u32) -> Expr {
    let half = |e: Expr| div(e, num(2.0));
    let (bx, by, bw, bl) = (w(b), w(b + 1), w(b + 3), w(b + 4));
    and(
        and(
            le(
                sub(gx.clone(), num(0.25)),
                add(bx.clone(), half(bw.clone())),
            ),
            le(sub(bx, half(bw)), add(gx, num(0.25))),
        ),
        and(
            le(
                sub(gy.clone(), num(0.25)),
                add(by.clone(), half(bl.clone())),
            ),
            le(sub(by, half(bl)), add(gy, num(0.25))),
        ),
    )
}

fn explore_program() -> Program {
    let lerp = |a: f64, b: f64, t: Expr| add(num(a), mul(sub(num(b), num(a)), t));
    let slot = SlotId(0);
    let settle = ex(
        ExprKind::Settle {
            param: 0,
            input: Box::new(ex(
                ExprKind::Coalesce {
                    slot,
                    default: Box::new(ex(
                        ExprKind::Builtin {
                            func: Builtin::RandomUnit,
                            args: vec![consts(&[3.0])],
                        },
                        3,
                    )),
                },
                3,
            )),
            steps: Box::new(num(30.0)),
        },
        3,
    );
    let mut nn = skill(
        "NeuralNetwork",
        &[0],
        &[],
        0,
        vec![Param {
            name: "brain".into(),
            kind: ParamKind::Ctrnn {
                inputs: 3,
                outputs: 3,
                hidden: 0,
                lo: -3.0,
                hi: 3.0,
            },
            offset: 0,
        }],
        block(
            vec![Stmt::WriteSlot {
                slot,
                value: settle,
            }],
            Some(outcome(0)),
        ),
    );
    nn.reads = vec![slot];
    nn.writes = vec![slot];

    // RobotMove: locals 0..3 target, 3..6 goal.
    let (gx, gy) = (l(3), l(4));
    let inside = and(
        and(le(num(0.0), gx.clone()), le(gx.clone(), w(0))),
        and(
            le(
                ex(
                    ExprKind::Unary {
                        op: UnOp::Neg,
                        expr: Box::new(div(w(1), num(2.0))),
                    },
                    1,
                ),
                gy.clone(),
            ),
            le(gy.clone(), div(w(1), num(2.0))),
        ),
    );
    let blocked = or(
        or(
            ex(
                ExprKind::Unary {
                    op: UnOp::Not,
                    expr: Box::new(inside),
                },
                1,
            ),
            overlaps_robot(gx.clone(), gy.clone(), TX),
        ),
        overlaps_robot(gx, gy, OX),
    );
    let mut mv = skill(
        "RobotMove",
        &[0, 1],
        &[],
        6,
        vec![],
        block(
            vec![
                Stmt::LetElse {
                    offset: 0,
                    slot,
                    else_block: block(vec![Stmt::Return(outcome(1))], None),
                },
                Stmt::Let {
                    offset: 3,
                    value: ex(
                        ExprKind::Pack(vec![
                            lerp(0.0, 5.0, l(0)),
                            lerp(-2.5, 2.5, l(1)),
                            lerp(-PI, PI, l(2)),
                        ]),
                        3,
                    ),
                },
                Stmt::Expr(if_(
                    blocked,
                    block(vec![Stmt::Return(outcome(1))], None),
                    None,
                    0,
                )),
                store_w(ROBOT, load(Base::Local, 3, 3)),
            ],
            Some(outcome(0)),
        ),
    );
    mv.reads = vec![slot];

    let exit = skill(
        "ExitSuccess",
        &[1],
        &[0],
        0,
        vec![],
        block(
            vec![],
            Some(if_(
                sees_robot(w(OX), w(OX + 1)),
                block(vec![store_w(SEEN, num(1.0))], Some(outcome(0))),
                Some(block(vec![], Some(outcome(1)))),
                1,
            )),
        ),
    );
    let found = if_(
        bin(BinOp::Eq, ex(ExprKind::Ending, 1), outcome(0)),
        block(vec![], Some(num(1.0))),
        Some(block(vec![], Some(num(0.0)))),
        1,
    );
    Program {
        world: room_world(),
        slots: vec![Slot {
            name: "net".into(),
            ty: "real[3]".into(),
            width: 3,
            shape: ValueShape::reals(3),
        }],
        fns: vec![sees_fn()],
        skills: vec![nn, mv, exit],
        rewards: vec![Reward {
            name: "found".into(),
            n_locals: 0,
            body: found,
            span: Span::DETACHED,
            role: fsac::check::ir::RewardRole::Reward,
        }],
        models: vec![],
        automata: vec![],
        outcomes: ["success", "failure", "timeout", "fault"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    }
}

/// The Figure 2 automaton with the genes of `examples/figure2.fsa`.
fn figure2() -> Fsa {
    let g17 = vec![
        0.0964, 0.3648, 0.3284, 0.0098, 0.8366, 0.6240, 0.9026, 0.3269, 0.1068, 0.9825, 0.9220,
        0.9345, 0.2937, 0.1649, 0.6425, 0.5895, 0.5674, 0.3043, 0.3639, 0.2922, 0.6245,
    ];
    let g54 = vec![
        0.8571, 0.7720, 0.4283, 0.0323, 0.1727, 0.3796, 0.3542, 0.4145, 0.4941, 0.9722, 0.2561,
        0.6570, 0.1394, 0.5116, 0.3239, 0.4402, 0.1480, 0.5926, 0.4117, 0.8411, 0.7506,
    ];
    let g52 = vec![
        0.4545, 0.9899, 0.9183, 0.6877, 0.6992, 0.2509, 0.1527, 0.4449, 0.1498, 0.4691, 0.0040,
        0.0608, 0.5214, 0.3331, 0.7935, 0.1457, 0.5325, 0.7699, 0.5729, 0.6270, 0.1175,
    ];
    // Genes mapped onto the weights' range `-3..3`, as the search maps them.
    let st = |number: u32, skill: u32, genes: Vec<f64>, next: Vec<Target>| State {
        number,
        skill: SkillId(skill),
        values: genes.iter().map(|g| -3.0 + g * (3.0 - -3.0)).collect(),
        next,
        name: None,
    };
    Fsa {
        name: "Figure2".into(),
        exits: vec!["success".into()],
        start: 0,
        states: vec![
            st(17, 0, g17, vec![Target::State(1)]),
            st(54, 0, g54, vec![Target::State(2)]),
            st(88, 1, vec![], vec![Target::State(3), Target::State(4)]),
            st(57, 2, vec![], vec![Target::State(4)]),
            st(52, 0, g52, vec![Target::State(2)]),
        ],
    }
}

fn explore_sim() -> Simulation {
    let skills = [SkillId(0), SkillId(1), SkillId(2)];
    Simulation::new(explore_program(), &skills, Some(0), 30).unwrap()
}

#[test]
fn explore_signatures_follow_the_ir() {
    let sim = explore_sim();
    let sigs = sim.skills();
    assert_eq!(sigs.len(), 3);
    assert_eq!(
        (sigs[0].name.as_str(), sigs[0].n_genes()),
        ("NeuralNetwork", 21)
    );
    assert_eq!(
        sigs[1].wired,
        vec!["success".to_string(), "failure".to_string()]
    );
    assert_eq!(sigs[2].exits, vec!["success".to_string()]);
    assert_eq!(sim.exits(), &["success".to_string()]);
}

#[test]
fn explore_worlds_are_valid_and_never_start_in_view() {
    let p = explore_program();
    let exe = Executable::walking_the_tree(p.clone());
    let mut s = Scratch::new();
    let mut r = rng(5);
    for _ in 0..500 {
        s.reset(&p);
        exe.interp(&mut s, &mut r).draw_world().unwrap();
        let wd = &s.world;
        assert!((3.3..5.0).contains(&wd[0]) && (3.3..5.0).contains(&wd[1]));
        assert!((wd[2] - wd[8]).abs() <= wd[5] / 2.0 + 1e-12);
        assert_eq!(wd[10], wd[7]);
        assert_eq!(wd[SEEN as usize], 0.0);
    }
}

#[test]
fn figure2_runs_with_consistent_stats_and_is_deterministic() {
    let sim = explore_sim();
    let fsa = figure2();
    let prepared = sim.prepare(&fsa);
    assert!(prepared.invalid().is_none());
    let a: Vec<_> = (0..300)
        .map(|t| sim.trial(&prepared, &mut rng(1000 + t)))
        .collect();
    let b: Vec<_> = (0..300)
        .map(|t| sim.trial(&prepared, &mut rng(1000 + t)))
        .collect();
    assert_eq!(a, b);
    let stats = sim.evaluate(&fsa, 2000, 77);
    // Parallel evaluation does not depend on the thread count.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    assert_eq!(one.install(|| sim.evaluate(&fsa, 2000, 77)), stats);
    assert_eq!(
        stats.successes + stats.failures + stats.timeouts + stats.faults,
        2000
    );
    assert_eq!(stats.faults, 0, "{:?}", sim.first_fault(&fsa, &stats, 77));
    assert_eq!(stats.failures, 0); // the only exit is success
    assert_eq!(stats.mean_reward, stats.success_rate);
    assert!(stats.mean_transitions > 3.0 && stats.mean_transitions <= 30.0);
}

#[test]
fn trace_records_every_step() {
    let p = explore_program();
    let fsa = figure2();
    let mut found_move = false;
    for seed in 0..50 {
        let mut trace = Trace::default();
        let r = run_trial(
            &p,
            &fsa,
            RunOptions {
                limit: 30,
                reward: Some(0),
            },
            &mut rng(seed),
            Some(&mut trace),
        );
        assert_eq!(trace.steps.len() as u32, r.outcome.transitions);
        assert_eq!(trace.world.len(), 19);
        assert_eq!(trace.steps[0].state_name, "NeuralNetwork_17");
        assert_eq!(trace.steps[0].outcome, "success");
        assert!(trace.steps[0].slots[0].value.is_some());
        assert!(trace.steps[0].changed.is_empty());
        for s in &trace.steps {
            if s.skill == "RobotMove" && s.outcome == "success" {
                found_move = true;
                assert!(s.changed.iter().any(|c| c.name.starts_with("robot.")));
            }
        }
        if r.outcome.ending == Ending::Exit(0) {
            assert_eq!(trace.ending, "success");
            assert_eq!(trace.reward, 1.0);
            assert!(trace
                .steps
                .last()
                .unwrap()
                .changed
                .iter()
                .any(|c| c.name == "seen"));
        }
    }
    assert!(found_move);
}

/// CPU seconds used by this thread so far (utime + stime from
/// `/proc/thread-self/stat`), so a busy machine does not skew the rate.
fn thread_cpu_secs() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Trials per second and per CPU second of `trial` on one thread.
fn rate<P: Problem>(label: &str, p: &P, fsa: &Fsa) {
    // `FSAC_RATE=word` measures only the runs whose label contains it (for profiling).
    if std::env::var("FSAC_RATE").is_ok_and(|w| !label.contains(&w)) {
        return;
    }
    let prepared = p.prepare(fsa);
    let n: u64 = std::env::var("FSAC_RATE_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200_000);
    let (mut successes, mut transitions) = (0u64, 0u64);
    let cpu0 = thread_cpu_secs();
    let t = std::time::Instant::now();
    for k in 0..n {
        let o = p.trial(&prepared, &mut fsac::rng::stream(1, &[k]));
        successes += (o.ending == Ending::Exit(0)) as u64;
        transitions += o.transitions as u64;
    }
    let secs = t.elapsed().as_secs_f64();
    let cpu = match (cpu0, thread_cpu_secs()) {
        (Some(a), Some(b)) if b > a => format!(", {:.0} trials per CPU second", n as f64 / (b - a)),
        _ => String::new(),
    };
    println!(
        "{label}: {n} trials in {secs:.3} s: {:.0} trials/s{cpu}; success {:.3}; mean transitions {:.2}",
        n as f64 / secs,
        successes as f64 / n as f64,
        transitions as f64 / n as f64
    );
}

/// Trials per second of a Figure-2-shaped explorer on one core: hand-built
/// IR, `examples/explore.fsa` through the checker, and the native world.
/// Run with: `cargo test --release --test it explore_throughput -- --ignored --nocapture`
#[test]
#[ignore]
fn explore_throughput() {
    rate(
        "hand-built IR, figure2.fsa genes",
        &explore_sim(),
        &figure2(),
    );
    let random = native::figure2(&mut fsac::rng::stream(1, &[0]));
    rate("explore.fsa, random genes", &explore_fsa_sim(), &random);
    rate(
        "native world, random genes",
        &native::Explore::new(30),
        &random,
    );
}

// ---- end to end: real `.fsa` text through the checker ----

// `tests/it/evolve.rs` includes the same file privately; a second copy
// here keeps the two test modules independent.
#[path = "../../benches/native/explore.rs"]
#[allow(clippy::duplicate_mod)]
mod native;

fn check_example(name: &str) -> fsac::check::Checked {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let text = std::fs::read_to_string(root.join(name)).unwrap();
    let checked = fsac::check::check(name, &text, &crate::support::examples_loader());
    assert!(!checked.has_errors(), "{name}: {:?}", checked.diagnostics);
    checked
}

fn explore_fsa_sim() -> Simulation {
    let checked = check_example("explore.fsa");
    let item = &checked.evolve[0];
    Simulation::from_evolve(checked.program.unwrap(), item).unwrap()
}

#[test]
fn explore_fsa_has_the_native_signatures() {
    let sim = explore_fsa_sim();
    let nat = native::Explore::new(30);
    assert_eq!(sim.skills(), nat.skills());
    assert_eq!(sim.exits(), nat.exits());
    assert_eq!(sim.options().limit, 30);
}

/// The interpreted `examples/explore.fsa` and the native Rust world give the
/// same trial, bit for bit, on the same stream.
#[test]
fn explore_fsa_matches_the_native_world_bit_for_bit() {
    let sim = explore_fsa_sim();
    let nat = native::Explore::new(30);
    let mut outcomes = [0u32; 3];
    for k in 0..20u64 {
        let fsa = native::figure2(&mut fsac::rng::stream(k, &[0]));
        let (ps, pn) = (sim.prepare(&fsa), nat.prepare(&fsa));
        for t in 0..100u64 {
            let a = sim.trial_result(&ps, &mut fsac::rng::stream(k, &[1, t]));
            let b = nat.trial(&pn, &mut fsac::rng::stream(k, &[1, t]));
            assert_eq!(a.outcome, b, "automaton {k}, trial {t}: {:?}", a.fault);
            outcomes[match b.ending {
                Ending::Exit(_) => 0,
                Ending::Timeout => 1,
                Ending::Fault => 2,
            }] += 1;
        }
    }
    // Both kinds of ending were exercised.
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "{outcomes:?}");
}

/// `examples/figure2.fsa` through the checker and the executor, traced.
#[test]
fn figure2_fsa_runs_through_the_executor() {
    let checked = check_example("figure2.fsa");
    let program = checked.program.as_ref().unwrap();
    let cf = checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == "Figure2")
        .expect("Figure2 is checked");
    let options = RunOptions {
        limit: cf.limit.unwrap_or(30),
        reward: cf.reward,
    };
    assert_eq!(options.limit, 30);
    assert!(options.reward.is_some());
    let exe = Executable::new(program.clone());
    let prepared = PreparedFsa::new(&exe, &cf.fsa, options);
    assert!(prepared.invalid().is_none(), "{:?}", prepared.invalid());
    let mut stats = Tally::new(prepared.exits());
    let mut scratch = Scratch::new();
    let mut first_fault = None;
    for t in 0..500u64 {
        let r = prepared.run_trial(&exe, &mut fsac::rng::stream(3, &[t]), &mut scratch, None);
        stats.add(&r.outcome);
        first_fault = first_fault.or(r.fault);
    }
    let stats = stats.finish();
    assert_eq!(stats.trials, 500);
    assert_eq!(stats.faults, 0, "{first_fault:?}");
    assert_eq!(stats.mean_reward, stats.success_rate);

    let mut trace = Trace::default();
    let r = run_trial(
        program,
        &cf.fsa,
        options,
        &mut fsac::rng::stream(3, &[0]),
        Some(&mut trace),
    );
    assert_eq!(trace.steps.len() as u32, r.outcome.transitions);
    assert_eq!(trace.steps[0].state_name, "NeuralNetwork_17");
    assert!(trace.world.iter().any(|f| f.name == "table.x"));
    assert!(serde_json::to_string(&trace).is_ok());
}

fn count_calls(e: &Expr) -> usize {
    let blk = |b: &Block| -> usize {
        b.stmts
            .iter()
            .map(|s| match s {
                Stmt::Let { value, .. }
                | Stmt::WriteSlot { value, .. }
                | Stmt::Return(value)
                | Stmt::Expr(value) => count_calls(value),
                Stmt::Store { value, .. } => count_calls(value),
                Stmt::For { lo, hi, body, .. } => {
                    count_calls(lo)
                        + count_calls(hi)
                        + count_calls(&ex(ExprKind::Block(body.clone()), 0))
                }
                Stmt::LetElse { .. } | Stmt::Break | Stmt::Continue => 0,
            })
            .sum::<usize>()
            + b.tail.as_deref().map_or(0, count_calls)
    };
    match &e.kind {
        ExprKind::Call { args, .. } => 1 + args.iter().map(count_calls).sum::<usize>(),
        ExprKind::Pack(v) | ExprKind::Builtin { args: v, .. } => v.iter().map(count_calls).sum(),
        ExprKind::Extract { expr, .. } | ExprKind::Unary { expr, .. } => count_calls(expr),
        ExprKind::Binary { lhs, rhs, .. }
        | ExprKind::Index {
            expr: lhs,
            index: rhs,
        } => count_calls(lhs) + count_calls(rhs),
        ExprKind::Settle { input, .. } => count_calls(input),
        ExprKind::Coalesce { default, .. } => count_calls(default),
        ExprKind::If {
            cond,
            then_block,
            else_block,
        } => count_calls(cond) + blk(then_block) + else_block.as_ref().map_or(0, blk),
        ExprKind::Block(b) => blk(b),
        _ => 0,
    }
}

/// Inlining removes the helper calls of RobotMove and changes no trial.
#[test]
fn inlining_changes_no_result() {
    let checked = check_example("figure2.fsa");
    let program = checked.program.clone().unwrap();
    let mut inlined = program.clone();
    fsac::sim::inline_calls(&mut inlined);
    let body = |p: &Program| match &p.skills[1].body {
        SkillImpl::Body(b) => ex(ExprKind::Block(b.clone()), 1),
        _ => unreachable!(),
    };
    assert_eq!(program.skills[1].name, "RobotMove");
    assert!(count_calls(&body(&program)) > 0);
    assert_eq!(count_calls(&body(&inlined)), 0);
    let cf = checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == "Figure2")
        .unwrap();
    let options = RunOptions {
        limit: 30,
        reward: cf.reward,
    };
    let (plain, inlined) = (
        Executable::walking_the_tree(program),
        Executable::walking_the_tree(inlined),
    );
    let (a, b) = (
        PreparedFsa::new(&plain, &cf.fsa, options),
        PreparedFsa::new(&inlined, &cf.fsa, options),
    );
    let mut scratch = Scratch::new();
    for t in 0..300u64 {
        let x = a.run_trial(&plain, &mut fsac::rng::stream(8, &[t]), &mut scratch, None);
        let y = b.run_trial(
            &inlined,
            &mut fsac::rng::stream(8, &[t]),
            &mut scratch,
            None,
        );
        assert_eq!(x, y, "trial {t}");
    }
}

/// One file given as text (no imports).
struct OneFile;

impl fsac::source::Loader for OneFile {
    fn load(&self, _: &str, path: &str) -> Result<(String, String), String> {
        Err(format!("{path}: no such file"))
    }
}

const NESTED: &str = r#"
world Counter {
    n: real = 0
}

skill Inc -> done {
    n = n + 1
    done
}

skill Check -> exit success | again {
    if n >= 3 { success } else { again }
}

fsa Inner -> done {
    start Inc_1
    state Inc_1 = Inc {
        done -> Inc_2
    }
    state Inc_2 = Inc {
        done -> exit done
    }
}

fsa Outer -> success {
    start Inner_1
    state Inner_1 = Inner {
        done -> Check_1
    }
    state Check_1 = Check {
        again -> Inner_1
    }
}
"#;

/// An automaton used as a skill runs on the same world and shares the
/// trial's transition counter.
#[test]
fn a_nested_automaton_runs_as_a_skill() {
    let checked = fsac::check::check("nested.fsa", NESTED, &OneFile);
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    let program = checked.program.clone().unwrap();
    let outer = checked.fsas.iter().find(|f| f.fsa.name == "Outer").unwrap();
    // Outer: Inner (1) + Inc, Inc (2) → n = 2; Check again; Inner (1 + 2) → n = 4; Check → success.
    let exe = Executable::new(program.clone());
    let run = |limit: u32| {
        let p = PreparedFsa::new(&exe, &outer.fsa, opts(limit));
        let mut trace = Trace::default();
        let r = p.run_trial(&exe, &mut rng(0), &mut Scratch::new(), Some(&mut trace));
        (r, trace)
    };
    let (r, trace) = run(30);
    assert_eq!(r.outcome.ending, Ending::Exit(0), "{:?}", r.fault);
    assert_eq!(r.outcome.transitions, 8);
    assert_eq!(trace.steps.len(), 8);
    assert_eq!(trace.steps[0].automaton, "Inner");
    assert_eq!(trace.steps[2].automaton, "Outer");
    assert_eq!(trace.steps[2].outcome, "done");
    assert!(trace.steps[0].changed.iter().any(|c| c.name == "n"));
    // The shared counter times out inside the nested run.
    let (r, _) = run(6);
    assert_eq!(
        (r.outcome.ending, r.outcome.transitions),
        (Ending::Timeout, 6)
    );
    // A program that lacks the automaton faults, with a message that says why.
    let mut lacking = program.clone();
    lacking.automata.clear();
    let lacking = Executable::new(lacking);
    let p = PreparedFsa::new(&lacking, &outer.fsa, opts(30));
    let r = p.run_trial(&lacking, &mut rng(0), &mut Scratch::new(), None);
    assert_eq!(r.fault.unwrap().code, Code::NotRunnable);
    // Through a Simulation: the skill subset is all rows; exits are the skills' own.
    let all: Vec<SkillId> = (0..program.skills.len() as u32).map(SkillId).collect();
    let sim = Simulation::new(program.clone(), &all, None, 30).unwrap();
    let stats = sim.evaluate(&outer.fsa, 10, 1);
    assert_eq!(
        stats.successes,
        10,
        "{:?}",
        sim.first_fault(&outer.fsa, &stats, 1)
    );
    assert_eq!(stats.mean_transitions, 8.0);
}

/// The shipped examples (an evolved explorer; the pre-grasp automaton with
/// the explorer nested and the trained classifier; Figure 2) give the same
/// trials walking the tree and as compiled closures.
#[test]
fn compiled_closures_run_the_examples_exactly_as_the_tree_walk() {
    for (file, name, trials) in [
        ("explorer.fsa", "Explorer", 300u64),
        ("pregrasp-evolved.fsa", "PreGrasp", 100),
        ("figure2.fsa", "Figure2", 300),
    ] {
        let checked = check_example(file);
        let item = checked.fsas.iter().find(|f| f.fsa.name == name).unwrap();
        let all: Vec<SkillId> = (0..checked.table.skills.len() as u32)
            .map(SkillId)
            .collect();
        let program = checked.program.clone().unwrap();
        let sim =
            Simulation::new(program.clone(), &all, item.reward, item.limit.unwrap_or(30)).unwrap();
        // What users run (the Simulation's executable) against the walk of the checked IR.
        let compiled = sim.executable();
        let walked = Executable::walking_the_tree(program);
        let (a, b) = (
            sim.prepare(&item.fsa),
            PreparedFsa::new(&walked, &item.fsa, sim.options()),
        );
        let mut scratch = Scratch::new();
        let mut successes = 0;
        for t in 0..trials {
            let (mut r1, mut r2) = (rng(t), rng(t));
            let x = a.run_trial(compiled, &mut r1, &mut scratch, None);
            let y = b.run_trial(&walked, &mut r2, &mut scratch, None);
            assert_eq!(x, y, "{file}, trial {t}");
            assert_eq!(r1, r2, "{file}, trial {t}: the streams moved differently");
            successes += u64::from(x.outcome.reward > 0.5);
        }
        assert!(successes > 0, "{file}: no trial succeeded");
    }
}

/// A `reject if` that always holds, through a one-expression function of
/// another file: the walk (not inlined) and the compiled closures (inlined)
/// report the same fault at the same span, the reject's own in the world's
/// file (found by the checker's mutation property test).
#[test]
fn an_inlined_call_keeps_its_span_in_faults() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("helpers.fsa"),
        "fn always(x: real) -> bool {\n    x > -1.0\n}\n",
    )
    .unwrap();
    let main = "use helpers.always\n\nworld W {\n    x: real = uniform(0, 1)\n    reject if always(x)\n}\n\nskill S -> exit success {\n    success\n}\n\nfsa F -> success {\n    start S_1\n    state S_1 = S {}\n}\n";
    std::fs::write(dir.path().join("main.fsa"), main).unwrap();
    let loader = crate::support::DirLoader {
        root: dir.path().to_path_buf(),
    };
    let checked = fsac::check::check("main.fsa", main, &loader);
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    let program = checked.program.clone().unwrap();
    let f = &checked.fsas[0];
    // `run_trial` runs both ways and asserts they agree, fault span included.
    let r = run_trial(&program, &f.fsa, opts(5), &mut rng(0), None);
    let fault = r.fault.expect("every draw is rejected");
    assert_eq!(fault.code, Code::RejectExhausted);
    assert_eq!(fault.span.source, SourceId(0), "the reject is in main.fsa");
}
