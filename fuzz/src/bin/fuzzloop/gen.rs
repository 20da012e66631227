//! Structured blow-ups that random mutation does not reach: one generator
//! per family, run at growing sizes, each size in its own child process
//! (`gen-one`) so it can be killed at the budget and its peak memory
//! (VmHWM) is its own. `gen` prints one table row per size.

use super::{vm_kb, Opts};
use fsac::rng::Rng;
use fsac::sim::ctrnn::Ctrnn;
use fsac::sim::{Executable, PreparedFsa, RunOptions, Scratch};
use fsac::source::SourceId;
use fsac::syntax;
use rand::SeedableRng;
use std::fmt::Write as _;
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

/// (family, what it builds, sizes to try in order).
pub const FAMILIES: &[(&str, &str, &[u64])] = &[
    (
        "records",
        "type T_k { a: T_k-1, b: T_k-1 }, a slot of T_k (2^(k+1) reals)",
        &[4, 8, 12, 16, 20, 24, 28, 31, 32],
    ),
    (
        "limit",
        "limit N on a two-state loop, run to the limit",
        &[1_000, 100_000, 10_000_000, 1_000_000_000, 4_294_967_295],
    ),
    (
        "vector",
        "slot real[N] and a world field random_unit(N)",
        &[1_000, 65_536, 65_537, 1_000_000, 4_294_967_295],
    ),
    (
        "ctrnn",
        "ctrnn(hidden: N) with its full gene list in a state",
        &[10, 100, 300, 1_000],
    ),
    (
        "ctrnn_decl",
        "ctrnn(hidden: N) declared in a skill, no state uses it",
        &[1_000, 100_000, 10_000_000, 4_294_967_295],
    ),
    (
        "rbf",
        "rbf_classifier(centers: N) on the 872-row reachability data",
        &[10, 100, 500, 872, 10_000, 4_294_967_295],
    ),
    (
        "nest_fsa",
        "k automata, each a state of the next",
        &[4, 16, 17, 100, 1_000],
    ),
    (
        "double_fsa",
        "k automata, each running the one below twice",
        &[4, 10, 16, 17, 24],
    ),
    (
        "paren",
        "const X = ((...1...)) k deep",
        &[100, 255, 256, 1_000, 100_000],
    ),
    (
        "binary",
        "const X = 1 + 1 + ... (k terms)",
        &[1_000, 10_000, 100_000, 1_000_000],
    ),
    (
        "unary",
        "const X = - - ... 1 (k signs)",
        &[100, 1_000, 10_000, 100_000],
    ),
    (
        "else_if",
        "if .. else if .. (k branches) in a function",
        &[100, 255, 1_000, 10_000],
    ),
    (
        "field_chain",
        "x.a.a.a... (k fields) on a record chain k deep",
        &[10, 100, 300, 1_000],
    ),
    (
        "double_const",
        "const C_k = C_k-1 + C_k-1 (k consts)",
        &[10, 20, 30, 40, 64],
    ),
    (
        "double_fn",
        "fn f_k(x) = f_k-1(x) + f_k-1(x), used in a skill",
        &[5, 10, 15, 20, 25],
    ),
    (
        "states",
        "one automaton with N chained states",
        &[100, 1_000, 10_000, 100_000],
    ),
    (
        "items",
        "N functions, each calling the previous",
        &[100, 1_000, 10_000, 50_000],
    ),
    (
        "nest_loop",
        "k `for i in 0..1000000` loops nested in a skill body",
        &[1, 2, 3, 4, 8, 64],
    ),
    (
        "loop_bound",
        "two nested `for i in 0..N` loops in a skill body",
        &[1_000, 3_000, 10_000, 1_000_000, 1_000_001],
    ),
    (
        "frame_chain",
        "k functions with four 65,536-wide locals, each calling the previous",
        &[4, 7, 8, 200, 5_000],
    ),
];

const PRELUDE: &str = "world W { x: real = uniform(0, 1) }\nskill S -> ok | again { if x > 0.5 { ok } else { again } }\n";

/// The text of one family at one size.
pub fn text(family: &str, k: u64) -> Option<String> {
    let mut t = String::new();
    let n = k as usize;
    match family {
        "records" => {
            t.push_str("type T0 { a: real, b: real }\n");
            for i in 1..=k {
                let _ = writeln!(t, "type T{i} {{ a: T{}, b: T{} }}", i - 1, i - 1);
            }
            let _ = writeln!(t, "slot s: T{k}\n{PRELUDE}fsa F -> done {{\n    start A\n    limit 10\n    state A = S {{\n        ok -> A\n        again -> A\n    }}\n}}");
        }
        "limit" => {
            let _ = write!(t, "{PRELUDE}fsa F -> done {{\n    start A\n    limit {k}\n    state A = S {{\n        ok -> A\n        again -> A\n    }}\n}}\n");
        }
        "vector" => {
            let _ = write!(t, "slot v: real[{k}]\nworld W {{ x: real = uniform(0, 1)\n    r: real[{k}] = random_unit({k}) }}\nskill S writes v -> ok | again {{ if x > 0.5 {{ ok }} else {{ again }} }}\nfsa F -> done {{\n    start A\n    limit 10\n    state A = S {{\n        ok -> A\n        again -> A\n    }}\n}}\n");
        }
        "ctrnn" | "ctrnn_decl" => {
            let _ = write!(t, "slot net: real[3]\n{PRELUDE}skill Net(brain: ctrnn(inputs: 3, outputs: 3, hidden: {k}, weights: -3..3)) reads net writes net -> success {{\n    net = brain.settle(net ?? random_unit(3), steps: 30)\n    success\n}}\n");
            if family == "ctrnn" {
                let genes = Ctrnn::n_genes(3, 3, n);
                t.push_str(
                    "fsa F -> done {\n    start A\n    limit 10\n    state A = Net(brain: [",
                );
                for g in 0..genes {
                    t.push_str(if g == 0 { "0.5" } else { ", 0.5" });
                }
                t.push_str("]) {\n        success -> A\n    }\n}\n");
            }
        }
        "rbf" => {
            let _ = write!(t, "model m = rbf_classifier(data: \"data/reachability.csv\", inputs: 5, classes: 3, centers: {k})\n{PRELUDE}skill C -> a | b {{ if m.classify([0.1, 0.2, 0.3, 0.4, 0.5]) != 0 {{ a }} else {{ b }} }}\nfsa F -> done {{\n    start A\n    limit 10\n    state A = C {{\n        a -> A\n        b -> A\n    }}\n}}\n");
        }
        "nest_fsa" | "double_fsa" => {
            t.push_str("skill S -> ok { ok }\nfsa F0 -> ok {\n    start A\n    state A = S {\n        ok -> exit ok\n    }\n}\n");
            for i in 1..=k {
                let p = i - 1;
                if family == "nest_fsa" {
                    let _ = writeln!(t, "fsa F{i} -> ok {{\n    start A\n    state A = F{p} {{\n        ok -> exit ok\n    }}\n}}");
                } else {
                    let _ = writeln!(t, "fsa F{i} -> ok {{\n    start A\n    limit 10\n    state A = F{p} {{\n        ok -> B\n    }}\n    state B = F{p} {{\n        ok -> exit ok\n    }}\n}}");
                }
            }
        }
        "paren" => {
            let _ = writeln!(t, "const X = {}1{}", "(".repeat(n), ")".repeat(n));
        }
        "binary" => {
            let _ = writeln!(t, "const X = 1{}", " + 1".repeat(n));
        }
        "unary" => {
            let _ = writeln!(t, "const X = {}1", "- ".repeat(n));
        }
        "else_if" => {
            t.push_str("fn f(a: real) -> real {\n    if a < 0 { 0 }");
            for i in 1..n {
                let _ = write!(t, " else if a < {i} {{ {i} }}");
            }
            t.push_str(" else { -1 }\n}\n");
        }
        "field_chain" => {
            t.push_str("type R0 { v: real }\n");
            for i in 1..=k {
                let _ = writeln!(t, "type R{i} {{ a: R{} }}", i - 1);
            }
            let _ = writeln!(t, "fn f(x: R{k}) -> real {{ x{}.v }}", ".a".repeat(n));
        }
        "double_const" => {
            t.push_str("const C0 = 1\n");
            for i in 1..=k {
                let _ = writeln!(t, "const C{i} = C{} + C{}", i - 1, i - 1);
            }
        }
        "double_fn" => {
            t.push_str("fn f0(x: real) -> real { x + 1 }\n");
            for i in 1..=k {
                let _ = writeln!(
                    t,
                    "fn f{i}(x: real) -> real {{ f{}(x) + f{}(x) }}",
                    i - 1,
                    i - 1
                );
            }
            let _ = write!(t, "world W {{ x: real = uniform(0, 1) }}\nskill S -> ok | again {{ if f{k}(x) > 0.5 {{ ok }} else {{ again }} }}\nfsa F -> done {{\n    start A\n    limit 10\n    state A = S {{\n        ok -> A\n        again -> A\n    }}\n}}\n");
        }
        "states" => {
            let _ = write!(
                t,
                "{PRELUDE}fsa F -> done {{\n    start A0\n    limit 1000\n"
            );
            for i in 0..n {
                let next = if i + 1 == n {
                    "exit done".to_string()
                } else {
                    format!("A{}", i + 1)
                };
                let _ = writeln!(
                    t,
                    "    state A{i} = S {{\n        ok -> {next}\n        again -> {next}\n    }}"
                );
            }
            t.push_str("}\n");
        }
        "items" => {
            t.push_str("fn f0(x: real) -> real { x }\n");
            for i in 1..n {
                let _ = writeln!(t, "fn f{i}(x: real) -> real {{ f{}(x) }}", i - 1);
            }
        }
        "nest_loop" | "loop_bound" => {
            let (depth, bound) = if family == "nest_loop" {
                (n, 1_000_000)
            } else {
                (2, k)
            };
            t.push_str(
                "world W { x: real = uniform(0, 1) }\nskill S -> ok | again {\n    let k = 0\n",
            );
            for d in 0..depth {
                let _ = writeln!(t, "{}for i{d} in 0..{bound} {{", "    ".repeat(d + 1));
            }
            let _ = writeln!(t, "{}k = k + 1", "    ".repeat(depth + 1));
            for d in (0..depth).rev() {
                let _ = writeln!(t, "{}}}", "    ".repeat(d + 1));
            }
            t.push_str("    if x > 0.5 { ok } else { again }\n}\nfsa F -> done {\n    start A\n    limit 10\n    state A = S {\n        ok -> exit done\n        again -> A\n    }\n}\n");
        }
        "frame_chain" => {
            t.push_str("fn f0(x: real) -> real {\n    let a = [x; 65536]\n    let b = a\n    let c = a\n    let d = a\n    d[0]\n}\n");
            for i in 1..n {
                let _ = writeln!(t, "fn f{i}(x: real) -> real {{\n    let a = [x; 65536]\n    let b = a\n    let c = a\n    let d = a\n    f{}(d[1])\n}}", i - 1);
            }
            let _ = write!(t, "world W {{ x: real = uniform(0, 1) }}\nskill S -> ok | again {{ if f{}(x) > 0.5 {{ ok }} else {{ again }} }}\nfsa F -> done {{\n    start A\n    limit 10\n    state A = S {{\n        ok -> exit done\n        again -> A\n    }}\n}}\n", n.saturating_sub(1));
        }
        _ => return None,
    }
    Some(t)
}

fn ms(d: Duration) -> String {
    format!("{:.1}", d.as_secs_f64() * 1000.0)
}

/// Resets the peak resident size, so VmHWM afterwards is this phase's.
fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// `gen-one FAMILY SIZE`: builds the text, runs parse, format, check and one
/// trial per automaton (at the automaton's own limit), printing a row.
pub fn one(o: &Opts) -> ExitCode {
    let (Some(family), Some(size)) = (o.rest.first(), o.rest.get(1).and_then(|s| s.parse().ok()))
    else {
        eprintln!("gen-one FAMILY SIZE");
        return ExitCode::from(2);
    };
    let Some(text) = text(family, size) else {
        eprintln!("no family {family}");
        return ExitCode::from(2);
    };
    reset_peak();
    let t = Instant::now();
    let parsed = syntax::parse(SourceId(0), &text);
    let parse = t.elapsed();
    let t = Instant::now();
    let fmt = if parsed.diagnostics.is_empty() {
        let once = syntax::format(&parsed.file, &parsed.trivia, &text);
        let _ = fsac_fuzz::parse_format(&text).map_err(|e| println!("PROPERTY {e}"));
        format!("{} B", once.len())
    } else {
        "-".into()
    };
    let format = t.elapsed();
    let t = Instant::now();
    let checked = fsac_fuzz::check_text(&text);
    let check = t.elapsed();
    let first: Vec<String> = checked
        .diagnostics
        .iter()
        .take(2)
        .map(|d| {
            format!(
                "{} {}",
                d.code.as_str(),
                d.message.chars().take(70).collect::<String>()
            )
        })
        .collect();
    let t = Instant::now();
    let mut run = String::from("-");
    if let (Some(program), false) = (checked.program.as_ref(), checked.has_errors()) {
        let exe = Executable::new(program.clone());
        let mut scratch = Scratch::new();
        let mut transitions = 0u64;
        let mut fault = None;
        for cf in &checked.fsas {
            let options = RunOptions {
                limit: cf.limit.unwrap_or(30),
                reward: cf.reward,
            };
            let prepared = PreparedFsa::new(&exe, &cf.fsa, options);
            let mut rng = Rng::seed_from_u64(1);
            let r = prepared.run_trial(&exe, &mut rng, &mut scratch, None);
            transitions += u64::from(r.outcome.transitions);
            fault = fault.or(r.fault.map(|f| f.code.as_str()));
        }
        run = format!("{} fsas, {transitions} transitions", checked.fsas.len());
        if let Some(code) = fault {
            run.push_str(&format!(", fault {code}"));
        }
    }
    let trial = t.elapsed();
    let peak = vm_kb("VmHWM:");
    println!(
        "| {family} | {size} | {} | {} | {} | {} | {} | {} | {run} | {} MB | {} |",
        text.len(),
        ms(parse),
        ms(format),
        fmt,
        ms(check),
        ms(trial),
        peak / 1024,
        if first.is_empty() {
            "clean".into()
        } else {
            first.join("; ").replace('|', "/")
        }
    );
    ExitCode::SUCCESS
}

/// `gen`: every family (or `--family`), sizes in order, stopping a family at
/// its first time-out or crash.
pub fn table(o: &Opts) -> ExitCode {
    let Ok(exe) = std::env::current_exe() else {
        return ExitCode::from(2);
    };
    println!("| family | size | bytes | parse ms | fmt ms | formatted | check ms | trial ms | trials | peak RSS | diagnostics |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (family, _, sizes) in FAMILIES {
        if o.family.as_deref().is_some_and(|f| f != *family) {
            continue;
        }
        for size in *sizes {
            let child = Command::new(&exe)
                .args(["gen-one", family, &size.to_string()])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn();
            let Ok(mut child) = child else {
                return ExitCode::from(2);
            };
            let start = Instant::now();
            let budget = Duration::from_secs(o.budget_s);
            let mut peak_mb = 0;
            let status = loop {
                if let Ok(Some(s)) = child.try_wait() {
                    break Some(s);
                }
                // The child's resident size, sampled, in case it is killed.
                let status = std::fs::read_to_string(format!("/proc/{}/status", child.id()))
                    .unwrap_or_default();
                if let Some(kb) = status
                    .lines()
                    .find_map(|l| l.strip_prefix("VmRSS:"))
                    .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
                {
                    peak_mb = peak_mb.max(kb / 1024);
                }
                if start.elapsed() > budget || peak_mb > o.max_rss_mb {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
                std::thread::sleep(Duration::from_millis(20));
            };
            let out = child
                .wait_with_output()
                .map(|o| {
                    (
                        String::from_utf8_lossy(&o.stdout).into_owned(),
                        String::from_utf8_lossy(&o.stderr).into_owned(),
                    )
                })
                .unwrap_or_default();
            match status {
                Some(s) if s.success() => print!("{}", out.0),
                Some(s) => {
                    let why = out.1.lines().last().unwrap_or("").replace('|', "/");
                    println!("| {family} | {size} | | | | | | | CRASH {s}: {why} | | |");
                    break;
                }
                None => {
                    println!(
                        "| {family} | {size} | | | | | | | KILLED after {:.1} s | >= {peak_mb} MB | |",
                        start.elapsed().as_secs_f64()
                    );
                    break;
                }
            }
        }
    }
    ExitCode::SUCCESS
}
