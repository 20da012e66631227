//! Issue 23's bounds slice: each diagnostic of `fsac check` once when one
//! checked file imports another (item 18), the texts of item 19, `fsac data
//! reachability` streamed (item 22), and the language's per-trial bounds
//! (item 10): the step budget, the call chain's frames, a generation's size.

use crate::support::{code, fsac_bin, root, stderr, stdout};
use std::path::Path;

const LIB: &str = "fn helper(a: int, b: int) -> real {\n    a / b\n}\n";
const MAIN: &str = "use lib.helper\nfn g(y: int) -> real { helper(y, 2) }\n";

fn lib_and_main() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("lib.fsa"), LIB).expect("write");
    std::fs::write(dir.path().join("main.fsa"), MAIN).expect("write");
    dir
}

fn check(dir: &Path, format: &str) -> std::process::Output {
    fsac_bin(&["check", "--format", format, "lib.fsa", "main.fsa"], dir)
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_json() {
    let dir = lib_and_main();
    let out = check(dir.path(), "json");
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert_eq!(lines[0]["code"], "W0201");
    assert_eq!(lines[0]["file"], "lib.fsa");
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_github() {
    let dir = lib_and_main();
    let out = check(dir.path(), "github");
    let text = stdout(&out);
    assert_eq!(text.matches("::warning ").count(), 1, "{text}");
    assert!(text.contains("file=lib.fsa,"), "{text}");
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_sarif() {
    let dir = lib_and_main();
    let out = check(dir.path(), "sarif");
    let log: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("one log");
    let results = log["runs"][0]["results"].as_array().expect("results");
    assert_eq!(results.len(), 1, "{results:?}");
    assert_eq!(results[0]["ruleId"], "W0201");
}

#[test]
fn an_imported_files_diagnostic_is_reported_once_in_text_credited_to_its_file() {
    let dir = lib_and_main();
    let out = check(dir.path(), "text");
    let text = stderr(&out);
    assert_eq!(text.matches("W0201").count(), 1, "{text}");
    assert!(text.contains("lib.fsa: ok, 1 warning"), "{text}");
    assert!(!text.contains("main.fsa: ok"), "{text}");
    // Checked alone, main still shows lib's warning, credited to lib.
    let out = fsac_bin(&["check", "main.fsa"], dir.path());
    let text = stderr(&out);
    assert_eq!(text.matches("W0201").count(), 1, "{text}");
    assert!(text.contains("lib.fsa: ok, 1 warning"), "{text}");
}

#[test]
fn a_file_named_with_and_without_dot_slash_is_one_file() {
    let dir = lib_and_main();
    let out = fsac_bin(
        &["check", "--format", "json", "./lib.fsa", "main.fsa"],
        dir.path(),
    );
    assert_eq!(stdout(&out).lines().count(), 1, "{}", stdout(&out));
}

#[test]
fn ci_page_pins_the_current_sarif_upload_action() {
    let page = std::fs::read_to_string(root().join("docs/ci.md")).expect("docs/ci.md");
    assert!(
        page.contains("github/codeql-action/upload-sarif@v4"),
        "{page}"
    );
    assert!(!page.contains("codeql-action/upload-sarif@v3"));
}

#[test]
fn e0105_explanation_knows_the_language_has_loops() {
    let out = fsac_bin(&["explain", "E0105"], &root());
    let text = stdout(&out);
    assert!(text.contains("E0105"), "{text}");
    assert!(!text.contains("no loops"), "{text}");
    assert!(text.contains("`for`"), "{text}");
}

// ---- item 10: the per-trial step budget ----

use fsac::check::limits::MAX_TRIAL_STEPS;
use fsac::evolve::{Ending, Problem};
use fsac::fsa::SkillId;
use fsac::sim::{Executable, PreparedFsa, Scratch, Simulation};

/// The world's draw takes 2,000,002 steps (two calls of `spin` and their
/// iterations), each run of `Loop` 3,003,000: a trial that runs `Loop` three
/// times passes the budget in its third run, in the inner loop, and only
/// when the draw's steps count too.
const BUDGET: &str = "\
fn spin(n: int) -> real {
    let k = 0
    for i in 0..n { k = k + 1 }
    k / 4000000.0
}
world W {
    x: real = uniform(0, 1) + spin(1000000) + spin(1000000)
}
skill Loop -> done | again {
    let k = 0
    for i in 0..3000 {
        for j in 0..1000 { k = k + 1 }
    }
    if x > 1.0 { done } else { again }
}
fsa F -> done {
    start A
    limit 3
    state A = Loop {
        done -> exit done
        again -> A
    }
}
";

struct One(&'static str);

impl fsac::Loader for One {
    fn load(&self, _: &str, path: &str) -> Result<(String, String), String> {
        Err(format!("{path}: no such file ({})", self.0))
    }
}

fn checked(text: &str) -> fsac::Checked {
    let checked = fsac::check("budget.fsa", text, &One("budget"));
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    checked
}

#[test]
fn a_trial_faults_when_its_steps_pass_the_budget_the_same_on_every_path() {
    let c = checked(BUDGET);
    let program = c.program.clone().expect("program");
    let item = &c.fsas[0];
    let all: Vec<SkillId> = (0..c.table.skills.len() as u32).map(SkillId).collect();
    let sim = Simulation::new(program.clone(), &all, item.reward, 3).expect("sim");
    let prepared = sim.prepare(&item.fsa);
    let walked = Executable::walking_the_tree(program);
    let walk = PreparedFsa::new(&walked, &item.fsa, sim.options());
    let n = 4;
    let stream = |t: u64| Simulation::test_stream(7, t);
    let mut lock: Vec<_> = (0..n).map(stream).collect();
    let batched = sim.trial_results(&prepared, &mut lock);
    let mut from: Vec<_> = (0..n).map(stream).collect();
    let starts: Vec<_> = from.iter_mut().map(|r| sim.start(r)).collect();
    let shared = sim.trial_results_from(&prepared, &starts, &mut from);
    let (mut faults, mut done) = (0, 0);
    for t in 0..n {
        let scalar = sim.trial_result(&prepared, &mut stream(t));
        let mut scratch = Scratch::new();
        let tree = walk.run_trial(&walked, &mut stream(t), &mut scratch, None);
        assert_eq!(scalar, tree, "trial {t}: closures and the tree walk");
        assert_eq!(scalar, batched[t as usize], "trial {t}: lockstep");
        assert_eq!(scalar, shared[t as usize], "trial {t}: from a drawn world");
        match scalar.outcome.ending {
            Ending::Fault => {
                faults += 1;
                let f = scalar.fault.expect("a fault");
                assert_eq!(f.code.as_str(), "E0650", "{f}");
                assert!(f.message.contains(&MAX_TRIAL_STEPS.to_string()), "{f}");
                let text = &BUDGET[f.span.start as usize..f.span.end as usize];
                assert_eq!(text, "0..1000", "the inner loop's range");
                assert_eq!(scalar.outcome.transitions, 3, "third run");
            }
            _ => {
                done += 1;
                assert!(scratch.steps() <= MAX_TRIAL_STEPS);
            }
        }
    }
    // x + 0.5 > 1 about half the time: both kinds of trial are here.
    assert!(faults > 0 && done > 0, "{faults} faults, {done} done");
}

/// The reproducer: two nested loops of a million iterations each
/// pass `check`; a trial now ends at the budget, in well under a minute.
#[test]
fn two_nested_million_loops_end_at_the_budget() {
    let text = "\
world W { x: real = uniform(0, 1) }
skill Spin -> done {
    let k = 0
    for i in 0..1000000 {
        for j in 0..1000000 { k = k + 1 }
    }
    done
}
fsa F -> done {
    start A
    state A = Spin {
        done -> exit done
    }
}
";
    let c = checked(text);
    let exe = Executable::new(c.program.clone().expect("program"));
    let options = fsac::RunOptions {
        limit: 5,
        reward: None,
    };
    let t = std::time::Instant::now();
    let r = PreparedFsa::new(&exe, &c.fsas[0].fsa, options).run_trial(
        &exe,
        &mut Simulation::test_stream(1, 0),
        &mut Scratch::new(),
        None,
    );
    let f = r.fault.expect("the budget ends the trial");
    assert_eq!(f.code.as_str(), "E0650");
    assert!(t.elapsed().as_secs() < 60);
}

/// The spec files under `dir`, recursively, in name order.
fn specs_under(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            specs_under(&p, out);
        } else if p.extension().is_some_and(|e| e == "fsa") {
            out.push(p);
        }
    }
}

/// The budget is far from anything shipped: every automaton of the
/// examples and of the tests' data, 50 trials each at its own limit, takes
/// at most a hundredth of it (the most is printed: `--nocapture`).
#[test]
fn shipped_examples_and_test_data_stay_far_below_the_step_budget() {
    let mut files = Vec::new();
    specs_under(&root().join("examples"), &mut files);
    specs_under(&root().join("tests/data"), &mut files);
    let (mut most, mut at, mut automata) = (0u64, String::new(), 0);
    for path in files {
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let loader = crate::support::DirLoader {
            root: path.parent().expect("dir").to_path_buf(),
        };
        let name = path
            .file_name()
            .expect("name")
            .to_string_lossy()
            .into_owned();
        let c = fsac::check(&name, &text, &loader);
        let Some(program) = c.program.clone().filter(|_| !c.has_errors()) else {
            continue;
        };
        let exe = Executable::new(program);
        let mut scratch = Scratch::new();
        for item in &c.fsas {
            automata += 1;
            let options = fsac::RunOptions {
                limit: item.limit.unwrap_or(30),
                reward: item.reward,
            };
            let prepared = PreparedFsa::new(&exe, &item.fsa, options);
            for t in 0..50 {
                let r = prepared.run_trial(
                    &exe,
                    &mut Simulation::test_stream(1, t),
                    &mut scratch,
                    None,
                );
                if let Some(f) = &r.fault {
                    assert_ne!(f.code.as_str(), "E0650", "{}: {f}", path.display());
                }
                if scratch.steps() > most {
                    most = scratch.steps();
                    at = format!("{} {}", path.display(), item.fsa.name);
                }
            }
        }
    }
    println!("most steps in a trial: {most} ({at}), over {automata} automata");
    assert!(automata > 10, "{automata}");
    assert!(most < MAX_TRIAL_STEPS / 100, "{most} steps: {at}");
}

// ---- item 10: the call chain's frames, bounded at check time ----

use fsac::check::limits::MAX_CALL_CHAIN_WIDTH;

/// `n` functions, each with four locals of 65,536 numbers (262,146 numbers
/// with its parameter and a temporary) and each calling the one before; a skill calls the last.
fn chain(n: usize) -> String {
    let mut t = String::from(
        "fn f0(x: real) -> real {\n    let a = [x; 65536]\n    let b = a\n    let c = a\n    let d = a\n    d[0]\n}\n",
    );
    for i in 1..n {
        t.push_str(&format!(
            "fn f{i}(x: real) -> real {{\n    let a = [x; 65536]\n    let b = a\n    let c = a\n    let d = a\n    f{}(d[1])\n}}\n",
            i - 1
        ));
    }
    t.push_str(&format!(
        "world W {{ x: real = uniform(0, 1) }}\nskill S -> done | again {{\n    if f{}(x) > 0.5 {{ done }} else {{ again }}\n}}\n",
        n - 1
    ));
    t
}

#[test]
fn two_hundred_chained_wide_frames_are_refused_at_the_call_with_the_numbers() {
    let text = chain(200);
    let c = fsac::check("chain.fsa", &text, &One("chain"));
    let found: Vec<_> = c
        .diagnostics
        .iter()
        .filter(|d| d.code.as_str() == "E0250")
        .collect();
    assert_eq!(found.len(), 1, "reported once: {:?}", c.diagnostics);
    let d = found[0];
    // 8 frames of 262,146 numbers pass 2,097,152: f7 calls the 7 below it.
    assert!(d.message.contains("2097168"), "{}", d.message);
    assert!(
        d.message.contains(&MAX_CALL_CHAIN_WIDTH.to_string()),
        "{}",
        d.message
    );
    let span = d.primary_span().expect("a span");
    assert_eq!(&text[span.start as usize..span.end as usize], "f6");
    assert!(c.program.is_none());
}

#[test]
fn a_chain_within_the_bound_checks_and_runs() {
    let text = chain(7);
    let c = fsac::check("chain.fsa", &text, &One("chain"));
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
}

// ---- item 10: a generation's size, bounded in the spec and on `--set` ----

const SEARCH: &str = "\
world W { x: real = uniform(0, 1) }
skill A -> l | r { if x > 0.5 { l } else { r } }
skill D -> l | exit success { if x > 0.9 { success } else { l } }
reward r = if exit == success { 1.0 } else { 0.0 }
evolve E {
    world: W
    skills: A, D
    reward: r
    population: 1000000
    initial_states: 100000
}
";

#[test]
fn a_first_generation_too_large_for_memory_is_refused_in_the_spec() {
    let c = fsac::check("search.fsa", SEARCH, &One("search"));
    let d = c
        .diagnostics
        .iter()
        .find(|d| d.code.as_str() == "E0550")
        .unwrap_or_else(|| panic!("{:?}", c.diagnostics));
    for n in [
        "1000000 automata",
        "100000 states",
        "128 + 8 × 0 genes",
        "MiB",
    ] {
        assert!(d.message.contains(n), "{n}: {}", d.message);
    }
    let span = d.primary_span().expect("span");
    assert_eq!(
        &SEARCH[span.start as usize..span.end as usize],
        "population: 1000000"
    );
    // Each within its own bound, and within the generation's together.
    let fits = SEARCH.replace("population: 1000000", "population: 20");
    let c = fsac::check("search.fsa", &fits, &One("search"));
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
}

#[test]
fn a_first_generation_too_large_for_memory_is_refused_on_set() {
    let dir = tempfile::tempdir().expect("temp dir");
    let fits = SEARCH.replace("population: 1000000", "population: 20");
    std::fs::write(dir.path().join("search.fsa"), fits).expect("write");
    let t = std::time::Instant::now();
    let out = fsac_bin(
        &[
            "evolve",
            "search.fsa",
            "-q",
            "--set",
            "population=1000000",
            "--set",
            "initial_states=100000",
        ],
        dir.path(),
    );
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("1000000 automata × 100000 states"), "{err}");
    assert!(t.elapsed().as_secs() < 30);
    assert!(!dir.path().join("e.evolved.fsa").exists());
}

// ---- item 22: `fsac data reachability` streamed ----

#[test]
fn reachability_data_keeps_its_bytes_to_a_file_and_to_stdout() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = fsac_bin(&["data", "reachability", "-o", "r.csv"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let committed = std::fs::read(root().join("examples/data/reachability.csv")).expect("data");
    assert_eq!(
        std::fs::read(dir.path().join("r.csv")).expect("r.csv"),
        committed
    );
    let out = fsac_bin(&["data", "reachability", "-o", "-"], dir.path());
    assert_eq!(out.stdout, committed);
    // No temporary file is left beside the output.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(names, ["r.csv"]);
}

/// A million rows (38 MB) under a 48 MB address-space limit: the whole CSV
/// built in memory (and its string doubling to 64 MB) cannot fit.
#[cfg(target_os = "linux")]
#[test]
fn a_million_reachability_rows_stream_in_bounded_memory() {
    let dir = tempfile::tempdir().expect("temp dir");
    let bin = env!("CARGO_BIN_EXE_fsac");
    let out = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 49152 && exec '{bin}' data reachability --rows 1000000 -o big.csv"
        ))
        .current_dir(dir.path())
        .output()
        .expect("sh runs");
    assert!(out.status.success(), "{out:?}");
    let text = std::fs::read_to_string(dir.path().join("big.csv")).expect("big.csv");
    assert_eq!(text.lines().count(), 1_000_001);
    let small = std::fs::read_to_string(root().join("examples/data/reachability.csv")).unwrap();
    assert!(
        text.starts_with(&small[..small.len() - 1]),
        "the first rows are the default's"
    );
}

// ---- item 22: `fuzzloop --help` ----

/// The stable fuzzing loop's binary (`.ci/run` builds it before the tests:
/// `cargo build --release --manifest-path fuzz/Cargo.toml --no-default-features
/// --bin fuzzloop --target-dir target`), or `FSAC_FUZZLOOP`.
fn fuzzloop() -> Option<std::path::PathBuf> {
    crate::support::external_tool("target/release/fuzzloop", || {
        let path = std::env::var_os("FSAC_FUZZLOOP")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| root().join("target/release/fuzzloop"));
        path.is_file().then_some(path)
    })
}

/// Runs `fuzzloop args`, killed after 20 s (a run that started would go on).
fn fuzzloop_ends(bin: &Path, args: &[&str]) -> (i32, String, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut child = std::process::Command::new(bin)
        .args(args)
        .arg("--findings")
        .arg(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("fuzzloop runs");
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed().as_secs() > 20 {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`fuzzloop {}` did not end", args.join(" "));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    (code(&out), stdout(&out), stderr(&out))
}

#[test]
fn fuzzloop_help_prints_usage_and_exits_for_every_subcommand() {
    let Some(bin) = fuzzloop() else { return };
    for cmd in ["run", "worker", "gen", "gen-one", "repro"] {
        for help in ["--help", "-h"] {
            let (status, out, _) = fuzzloop_ends(&bin, &[cmd, help]);
            assert_eq!(status, 0, "{cmd} {help}");
            assert!(out.contains("usage:"), "{cmd} {help}: {out}");
        }
        let (status, _, err) = fuzzloop_ends(&bin, &[cmd, "--no-such-flag"]);
        assert_eq!(status, 2, "{cmd} --no-such-flag");
        assert!(
            err.contains("--no-such-flag") && err.contains("usage:"),
            "{err}"
        );
    }
}
