//! Issue 23 item 10's last two gaps: every call is a step of the trial, the
//! same in the compiled closures (where calls of one-expression functions
//! are inlined) and in the reference walk (where they are not); and an array
//! fill `[v; N]` is one IR node whatever N, so checking a spec full of large
//! fills takes memory that does not grow with their lengths.

use fsac::check::ir::{Program, SkillImpl};
use fsac::check::limits::MAX_TRIAL_STEPS;
use fsac::evolve::Ending;
use fsac::sim::{Executable, PreparedFsa, Scratch, Simulation, Trace, TrialResult};

struct One;

impl fsac::Loader for One {
    fn load(&self, _: &str, path: &str) -> Result<(String, String), String> {
        Err(format!("{path}: no such file"))
    }
}

fn checked(text: &str) -> fsac::Checked {
    let c = fsac::check("bounds.fsa", text, &One);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    c
}

/// Trial `t` of the first automaton, run by the compiled closures (inlined,
/// as users run it) and by the walk of the program as checked: the results,
/// the streams' positions, the drawn worlds and the steps taken must agree.
/// Returns the result, the steps and the drawn world.
fn both_ways(c: &fsac::Checked, limit: u32, t: u64) -> (TrialResult, u64, Trace) {
    let program = c.program.clone().expect("program");
    let options = fsac::RunOptions {
        limit,
        reward: c.fsas[0].reward,
    };
    // Machine code (where a body compiles), closures, the walk: all three count steps.
    let jit = Executable::with_engine(program.clone(), fsac::sim::Engine::Jit);
    let compiled = Executable::with_engine(program.clone(), fsac::sim::Engine::Closures);
    let walked = Executable::walking_the_tree(program);
    let mut out = Vec::new();
    for exe in [&jit, &compiled, &walked] {
        let mut rng = Simulation::test_stream(3, t);
        let mut scratch = Scratch::new();
        let mut trace = Trace::default();
        let r = PreparedFsa::new(exe, &c.fsas[0].fsa, options).run_trial(
            exe,
            &mut rng,
            &mut scratch,
            Some(&mut trace),
        );
        out.push((r, scratch.steps(), trace, rng));
    }
    let walk = out.pop().expect("walk");
    for (closures, what) in out.iter().zip(["machine code", "closures"]) {
        assert_eq!(closures.0, walk.0, "trial {t}: {what} and the walk");
        assert_eq!(closures.1, walk.1, "trial {t}: {what}: steps taken");
        assert_eq!(closures.2, walk.2, "trial {t}: {what}: traces");
        assert_eq!(closures.3, walk.3, "trial {t}: {what}: streams");
    }
    (walk.0, walk.1, walk.2)
}

/// Whether a skill of `c` runs as machine code, so that its steps are the
/// compiled code's count (a build without the backend has none to check).
fn a_skill_compiles(c: &fsac::Checked) -> bool {
    let exe = Executable::with_engine(c.program.clone().expect("program"), fsac::sim::Engine::Jit);
    !cfg!(feature = "jit") || exe.jit_report().iter().any(|r| matches!(r, Ok(true)))
}

fn span_text(text: &str, r: &TrialResult) -> String {
    let f = r.fault.as_ref().expect("a fault");
    text[f.span.start as usize..f.span.end as usize].to_string()
}

// ---- (a) every call is a step, in both engines ----

/// `inc` is one expression with a cheap argument: the closures inline it.
/// The world's draw takes one step (its call of `inc`); each run of `Loop`
/// takes 3000 outer and 3,000,000 inner iterations and 3,000,000 calls. The
/// second run passes the budget at step 10,000,001 of the trial, which is
/// a call of `inc` in the inner loop (the iterations and calls alternate:
/// counting the calls puts the step past the budget on a call). Without the
/// calls, two runs take 6,006,000 steps and end at the limit.
const MIX: &str = "\
fn inc(k: real) -> real { k + 1.0 }
world W { x: real = inc(uniform(0, 1)) }
skill Loop -> done | again {
    let k = 0.0
    for i in 0..3000 {
        for j in 0..1000 { k = inc(k) }
    }
    if x > 3.0 { done } else { again }
}
fsa F -> done {
    start A
    state A = Loop {
        done -> exit done
        again -> A
    }
}
";

#[test]
fn calls_of_one_expression_functions_are_steps_the_same_in_both_engines() {
    let c = checked(MIX);
    assert!(a_skill_compiles(&c), "Loop runs as machine code");
    for t in 0..2 {
        let (r, steps, _) = both_ways(&c, 2, t);
        assert_eq!(r.outcome.ending, Ending::Fault, "{r:?}");
        let f = r.fault.as_ref().expect("a fault");
        assert_eq!(f.code.as_str(), "E0650", "{f}");
        assert_eq!(steps, MAX_TRIAL_STEPS + 1);
        assert_eq!(r.outcome.transitions, 2, "in the second run");
        assert_eq!(span_text(MIX, &r), "inc(k)", "{f}");
    }
    // One run fits: 1 + 6,003,000 steps.
    let (r, steps, _) = both_ways(&c, 1, 0);
    assert_eq!(r.outcome.ending, Ending::Timeout, "{r:?}");
    assert_eq!(steps, 6_003_001);
}

/// A binary tree of calls 24 deep, with no loop anywhere: 2^24 − 1 calls
/// of functions of one expression, which the closures inline a few levels
/// deep and call below. Nothing else bounds it (no recursion, but a call
/// tree doubles at every level), so the calls must count.
fn call_tree(depth: usize) -> String {
    let mut t = String::from("fn f0(x: real) -> real { x * 0.5 + 0.25 }\n");
    for i in 1..depth {
        t.push_str(&format!(
            "fn f{i}(x: real) -> real {{ f{j}(x) + f{j}(x) }}\n",
            j = i - 1
        ));
    }
    t.push_str(&format!(
        "world W {{ x: real = uniform(0, 1) }}\nskill S -> done {{\n    let y = f{}(x)\n    done\n}}\nfsa F -> done {{\n    start A\n    state A = S {{\n        done -> exit done\n    }}\n}}\n",
        depth - 1
    ));
    t
}

#[test]
fn a_tree_of_one_expression_calls_ends_at_the_budget_the_same_in_both_engines() {
    let text = call_tree(24);
    let c = checked(&text);
    let (r, steps, _) = both_ways(&c, 3, 0);
    let f = r.fault.as_ref().expect("the budget ends the trial");
    assert_eq!(f.code.as_str(), "E0650", "{f}");
    assert_eq!(steps, MAX_TRIAL_STEPS + 1);
    let at = span_text(&text, &r);
    assert!(
        at.starts_with('f') && at.ends_with("(x)"),
        "a call of the tree: {at}"
    );
    // A smaller tree runs to its end and takes one step per call.
    let text = call_tree(12);
    let (r, steps, _) = both_ways(&checked(&text), 3, 0);
    assert_eq!(r.outcome.ending, Ending::Exit(0), "{r:?}");
    assert_eq!(steps, (1 << 12) - 1);
}

// ---- (b) an array fill is one node ----

/// Expression and statement nodes of a program (worlds, skills, rewards,
/// functions): what checking it holds.
fn nodes(p: &Program) -> usize {
    p.node_count()
}

/// `n` functions, each with two fills of 65,536 numbers (one computed, one
/// constant), called by the world's draw; plus small fills whose values
/// are checked (a record, nested arrays, a draw computed once).
fn fills(n: usize) -> String {
    let mut t = String::new();
    for i in 0..n {
        t.push_str(&format!(
            "fn f{i}(x: real) -> real {{\n    let a = [x; 65536]\n    let b = [1.5; 65536]\n    a[{i}] + b[65535] + sum(a)\n}}\n"
        ));
    }
    t.push_str("type P { x: real, on: bool }\n");
    t.push_str("world W {\n    x: real = uniform(0, 1)\n");
    for i in 0..n {
        t.push_str(&format!("    y{i}: real = f{i}(x)\n"));
    }
    t.push_str(
        "    ps: P[3] = [P(x, true); 3]\n    grid: real[3][2] = [[x, 2.0]; 3]\n    draws: real[4] = [uniform(0, 1); 4]\n    c: real[3] = [0.25; 3] * 2.0\n}\n",
    );
    t.push_str("skill S -> done { done }\nfsa F -> done {\n    start A\n    state A = S {\n        done -> exit done\n    }\n}\n");
    t
}

#[test]
fn array_fills_take_nodes_that_do_not_grow_with_their_length() {
    let n = 20;
    let text = fills(n);
    let c = checked(&text);
    let program = c.program.as_ref().expect("program");
    let size = nodes(program);
    // Each function is a few dozen nodes; 65,536 loads each would be millions.
    assert!(size < 100 * (n + 1), "{size} nodes");
    // Inlining and compiling keep that: the same count after inlining.
    let mut inlined = program.clone();
    fsac::sim::inline_calls(&mut inlined);
    assert!(nodes(&inlined) < 100 * (n + 1), "{} nodes", nodes(&inlined));
    assert!(matches!(inlined.skills[0].body, SkillImpl::Body(_)));
    // The values are the fills' values.
    for t in 0..3 {
        let (r, _, trace) = both_ways(&c, 3, t);
        assert_eq!(r.outcome.ending, Ending::Exit(0), "{r:?}");
        // A field's numbers, its members' (`ps[0].x`, ...) in layout order.
        let field = |name: &str| -> Vec<f64> {
            let parts: Vec<_> = trace
                .world
                .iter()
                .filter(|f| {
                    f.name == name
                        || f.name.starts_with(&format!("{name}["))
                        || f.name.starts_with(&format!("{name}."))
                })
                .collect();
            assert!(!parts.is_empty(), "{name}: {:?}", trace.world);
            parts.iter().flat_map(|f| f.value.clone()).collect()
        };
        let x = field("x")[0];
        let sum = (1..65536).fold(x, |s, _| s + x);
        for i in 0..n {
            assert_eq!(field(&format!("y{i}")), [x + 1.5 + sum], "y{i}");
        }
        assert_eq!(field("ps"), [x, 1.0, x, 1.0, x, 1.0]);
        assert_eq!(field("grid"), [x, 2.0, x, 2.0, x, 2.0]);
        let d = field("draws");
        assert!(d.iter().all(|&v| v == d[0]) && d[0] != x, "one draw: {d:?}");
        assert_eq!(field("c"), [0.5, 0.5, 0.5]);
    }
}

/// A constant may still be a fill, and its elements constants (a guard:
/// this passes before and after fills became one node).
#[test]
fn constant_fills_are_constants() {
    let text = "\
const Z = [0.5; 3]
const ZZ = [Z; 2]
const S = Z[0] + ZZ[1][2] + 1.0
world W { x: real = uniform(0, 1) + S }
skill S1 -> done { done }
fsa F -> done {
    start A
    state A = S1 {
        done -> exit done
    }
}
";
    let c = checked(text);
    let (_, _, trace) = both_ways(&c, 3, 0);
    let x = trace.world[0].value[0];
    assert!((2.0..3.0).contains(&x), "{x}");
}

/// A fault inside an inlined body is at the callee's span, as in the walk
/// (inlining once moved the body's own span to the call).
#[test]
fn a_fault_at_the_root_of_an_inlined_body_keeps_the_callees_span() {
    let text = "\
fn rem(a: int, b: int) -> int { a % b }
world W { n: int = uniform_int(1, 3) }
skill S -> done {
    let r = rem(n, 0)
    done
}
fsa F -> done {
    start A
    state A = S {
        done -> exit done
    }
}
";
    let c = checked(text);
    let (r, steps, _) = both_ways(&c, 3, 0);
    assert_eq!(
        r.fault.as_ref().map(|f| f.code.as_str()),
        Some("E0604"),
        "{r:?}"
    );
    assert_eq!(span_text(text, &r), "a % b");
    assert_eq!(steps, 1, "the call");
}

/// `f(g(k), g(1.0))` is inlined whole: the argument calls' steps, then
/// the call's own. With 0 to 3 iterations of a loop before, the step past
/// the budget falls on each of the loop, `g(k)`, `g(1.0)` and `f`, and the
/// two engines fault at the same one.
#[test]
fn nested_inlined_calls_step_in_the_walks_order() {
    let mut seen = Vec::new();
    for before in 0..4 {
        let text = format!(
            "\
fn g(x: real) -> real {{ x + 1.0 }}
fn f(a: real, b: real) -> real {{ a * b * 0.5 }}
world W {{ x: real = uniform(0, 1) }}
skill S -> done {{
    let k = x
    for i in 0..{before} {{ k = k + 1.0 }}
    for i in 0..2500 {{
        for j in 0..1000 {{ k = f(g(k), g(1.0)) }}
    }}
    done
}}
fsa F -> done {{
    start A
    state A = S {{
        done -> exit done
    }}
}}
"
        );
        let c = checked(&text);
        assert!(a_skill_compiles(&c), "S runs as machine code");
        let (r, steps, _) = both_ways(&c, 3, 0);
        assert_eq!(r.fault.as_ref().map(|f| f.code.as_str()), Some("E0650"));
        assert_eq!(steps, MAX_TRIAL_STEPS + 1);
        seen.push(span_text(&text, &r));
    }
    seen.sort();
    assert_eq!(seen, ["0..1000", "f(g(k), g(1.0))", "g(1.0)", "g(k)"]);
}
