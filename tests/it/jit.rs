//! The machine-code backend (`sim::jit`) against the closures and the
//! reference tree walk, trial by trial: result (outcome, reward bits,
//! transitions, fault with its span) and the stream's position after the
//! trial, scalar and in lockstep, on every shipped example, on random
//! automata over each file's `evolve` skills, and on the faulting programs
//! under `tests/data/`. Which bodies compiled is checked too, so a body that
//! silently fell back to its closures cannot pass for compiled code.

use crate::support::{examples_loader, fsac_command, root, DirLoader};
use fsac::check::Checked;
use fsac::evolve::operators::random_genome;
use fsac::evolve::{Ending, Problem, Shape};
use fsac::fsa::{Fsa, SkillId};
use fsac::rng::Rng;
use fsac::settings::Settings;
use fsac::sim::{Engine, Executable, Simulation};
use rand::Rng as _;
use std::path::Path;

fn load(dir: &Path, file: &str) -> Checked {
    let text = std::fs::read_to_string(dir.join(file)).unwrap();
    let checked = if dir.ends_with("examples") {
        fsac::check::check(file, &text, &examples_loader())
    } else {
        fsac::check::check(
            file,
            &text,
            &DirLoader {
                root: dir.to_path_buf(),
            },
        )
    };
    assert!(!checked.has_errors(), "{file}: {:?}", checked.diagnostics);
    checked
}

/// The same simulation three ways: walked, closures, machine code.
struct Three {
    walk: Simulation,
    closures: Simulation,
    jit: Simulation,
}

fn three(checked: &Checked, skills: &[SkillId], reward: Option<usize>, limit: u32) -> Three {
    let program = checked.program.clone().unwrap();
    let sim = |exe| Simulation::on(exe, skills, reward, limit).unwrap();
    Three {
        walk: sim(Executable::walking_the_tree(program.clone())),
        closures: sim(Executable::with_engine(program.clone(), Engine::Closures)),
        jit: sim(Executable::with_engine(program, Engine::Jit)),
    }
}

/// Trials `0..n` of `fsa` all three ways, scalar, and the closures and the
/// machine code in lockstep; the faults and successes seen.
fn compare(t3: &Three, fsa: &Fsa, n: u64, stream: impl Fn(u64) -> Rng, what: &str) -> (u64, u64) {
    let (pw, pc, pj) = (
        t3.walk.prepare(fsa),
        t3.closures.prepare(fsa),
        t3.jit.prepare(fsa),
    );
    let mut lc: Vec<Rng> = (0..n).map(&stream).collect();
    let mut lj: Vec<Rng> = (0..n).map(&stream).collect();
    let (bc, bj) = (
        t3.closures.trial_results(&pc, &mut lc),
        t3.jit.trial_results(&pj, &mut lj),
    );
    let (mut faults, mut ok) = (0, 0);
    for t in 0..n {
        let (mut rw, mut rc, mut rj) = (stream(t), stream(t), stream(t));
        let w = t3.walk.trial_result(&pw, &mut rw);
        let c = t3.closures.trial_result(&pc, &mut rc);
        let j = t3.jit.trial_result(&pj, &mut rj);
        assert_eq!(j, c, "{what}: trial {t}: machine code and closures differ");
        assert_eq!(j, w, "{what}: trial {t}: machine code and the walk differ");
        assert_eq!(
            j.outcome.reward.to_bits(),
            w.outcome.reward.to_bits(),
            "{what}: trial {t}: reward bits"
        );
        assert_eq!(rj, rc, "{what}: trial {t}: the streams moved differently");
        assert_eq!(rj, rw, "{what}: trial {t}: the streams moved differently");
        assert_eq!(rj.random::<u64>(), rw.random::<u64>(), "{what}: trial {t}");
        let (a, b) = (&bj[t as usize], &bc[t as usize]);
        assert_eq!(
            a, b,
            "{what}: trial {t}: lockstep machine code and closures"
        );
        assert_eq!(a, &j, "{what}: trial {t}: lockstep and scalar machine code");
        assert_eq!(
            lj[t as usize], lc[t as usize],
            "{what}: trial {t}: lockstep streams"
        );
        faults += u64::from(j.outcome.ending == Ending::Fault);
        ok += u64::from(j.outcome.reward > 0.5);
    }
    (faults, ok)
}

fn random_automata(sim: &Simulation, count: usize, seed: u64) -> Vec<Fsa> {
    let shape = Shape::from_skills(sim.skills());
    let settings = Settings::default();
    let mut rng = fsac::rng::stream(seed, &[]);
    (0..count)
        .map(|k| {
            random_genome(&shape, 1 + k % 10, &settings, &mut rng).to_fsa(
                "candidate",
                &shape,
                sim.exits(),
            )
        })
        .collect()
}

/// Every `fsa` item of the file on its own skills, and random automata
/// over every `evolve` item's; how many bodies compiled and the faults and
/// successes seen.
fn compare_file(dir: &Path, file: &str, trials: u64) -> (usize, u64, u64) {
    let checked = load(dir, file);
    let all: Vec<SkillId> = (0..checked.table.skills.len() as u32)
        .map(SkillId)
        .collect();
    let (mut faults, mut ok) = (0, 0);
    for (k, item) in checked.fsas.iter().enumerate() {
        let t3 = three(&checked, &all, item.reward, item.limit.unwrap_or(30));
        let (f, o) = compare(
            &t3,
            &item.fsa,
            trials,
            |t| fsac::rng::stream(7 + k as u64, &[t]),
            &format!("{file}: {}", item.fsa.name),
        );
        faults += f;
        ok += o;
    }
    for (k, item) in checked.evolve.iter().enumerate() {
        let t3 = three(&checked, &item.skills, item.reward, 30);
        for (r, fsa) in random_automata(&t3.jit, 12, 3 + k as u64)
            .iter()
            .enumerate()
        {
            let (f, o) = compare(
                &t3,
                fsa,
                trials / 4 + 1,
                |t| fsac::rng::stream(1000 + r as u64, &[t]),
                &format!("{file}: random automaton {r} of {}", item.name),
            );
            faults += f;
            ok += o;
        }
    }
    let program = checked.program.clone().unwrap();
    let report = Executable::with_engine(program, Engine::Jit).jit_report();
    let compiled = report.iter().filter(|r| matches!(r, Ok(true))).count();
    assert!(compiled > 0, "{file}: no body was compiled: {report:?}");
    (compiled, faults, ok)
}

/// Every skill body of the exploration task is machine code: none fell back.
#[test]
fn the_bodies_of_explore_fsa_are_compiled() {
    let checked = load(&root().join("examples"), "explore.fsa");
    let program = checked.program.clone().unwrap();
    let names: Vec<String> = program.skills.iter().map(|s| s.name.clone()).collect();
    let exe = Executable::with_engine(program, Engine::Jit);
    assert_eq!(exe.jit_note(), None);
    let report = exe.jit_report();
    for (name, r) in names.iter().zip(&report) {
        assert_eq!(r, &Ok(true), "{name} was not compiled");
    }
    for n in ["NeuralNetwork", "RobotMove", "ExitSuccess"] {
        assert!(
            names.iter().any(|x| x == n),
            "{n} is not a skill of explore.fsa"
        );
    }
    // Its world's draw, rejects and reward too.
    let (init, rejects, rewards) = exe.jit_report_world();
    assert!(init, "the world's draw was not compiled");
    assert!(
        !rejects.is_empty() && rejects.iter().all(|&r| r),
        "{rejects:?}"
    );
    assert!(
        !rewards.is_empty() && rewards.iter().all(|&r| r),
        "{rewards:?}"
    );
    // And the closures engine compiles none.
    let closures = Executable::with_engine(checked.program.unwrap(), Engine::Closures);
    assert!(closures.jit_report().iter().all(|r| r == &Ok(false)));
}

#[test]
fn the_shipped_examples_run_the_same_compiled() {
    let dir = root().join("examples");
    for (file, trials) in [
        ("explorer.fsa", 300u64),
        ("figure2.fsa", 200),
        ("pregrasp-evolved.fsa", 120),
        ("targets-evolved.fsa", 120),
        ("targets-baseline.fsa", 60),
        ("hop-evolved.fsa", 120),
        ("hop-baseline.fsa", 60),
        ("tidy.fsa", 60),
    ] {
        let (compiled, _, _) = compare_file(&dir, file, trials);
        assert!(compiled > 0, "{file}: no body was compiled");
    }
}

#[test]
fn random_explorers_run_the_same_compiled() {
    let checked = load(&root().join("examples"), "explore.fsa");
    let item = &checked.evolve[0];
    let t3 = three(&checked, &item.skills, item.reward, 30);
    let mut ok = 0;
    for (k, fsa) in random_automata(&t3.jit, 30, 21).iter().enumerate() {
        let (_, o) = compare(
            &t3,
            fsa,
            60,
            |t| fsac::rng::stream(k as u64, &[t]),
            &format!("random explorer {k}"),
        );
        ok += o;
    }
    assert!(ok > 0, "no random explorer succeeded");
}

/// Faulting programs: the same faults at the same spans (they are part of
/// the trial results compared).
#[test]
fn faulting_programs_fault_the_same_compiled() {
    let mut faults = 0;
    for (dir, file) in [
        ("tests/data/arrays", "faults.fsa"),
        ("tests/data/arrays", "count.fsa"),
        ("tests/data/arrays", "enum_choice.fsa"),
        ("tests/data/arrays", "every_construct.fsa"),
        ("tests/data/runs", "all_faults.fsa"),
        ("tests/data/runs", "named_exits.fsa"),
        ("tests/data/runs", "nan_reward.fsa"),
        ("tests/data/runs", "typed_slots.fsa"),
        ("tests/data/lockstep", "mixed.fsa"),
    ] {
        let (compiled, f, _) = compare_file(&root().join(dir), file, 40);
        assert!(compiled > 0, "{dir}/{file}: no body was compiled");
        faults += f;
    }
    assert!(
        faults > 0,
        "no trial faulted: the fault paths went untested"
    );
}

/// `--engine` and the `FSAC_ENGINE` variable choose the code (the flag
/// over the variable), `fsac eval` prints the same bytes with each, and a
/// value that names no engine is refused.
#[test]
fn the_engine_flag_and_variable_choose_and_change_nothing() {
    let dir = root().join("examples");
    let run = |extra: &[&str], var: Option<&str>| {
        let mut c = fsac_command();
        c.args(["eval", "explorer.fsa", "--trials", "300", "--threads", "1"])
            .args(extra)
            .current_dir(&dir);
        match var {
            Some(v) => c.env("FSAC_ENGINE", v),
            None => c.env_remove("FSAC_ENGINE"),
        };
        c.output().expect("fsac runs")
    };
    let jit = run(&[], None);
    assert!(
        jit.status.success(),
        "{}",
        String::from_utf8_lossy(&jit.stderr)
    );
    assert!(String::from_utf8_lossy(&jit.stdout).contains("success rate"));
    for (extra, var) in [
        (&["--engine", "closures"][..], None),
        (&[][..], Some("closures")),
        (&["--engine", "jit"][..], Some("closures")),
        (&["--engine", "closures"][..], Some("jit")),
    ] {
        let other = run(extra, var);
        assert!(other.status.success(), "{extra:?} {var:?}");
        assert_eq!(
            String::from_utf8_lossy(&other.stdout),
            String::from_utf8_lossy(&jit.stdout),
            "{extra:?} with FSAC_ENGINE={var:?}"
        );
    }
    let bad = run(&[], Some("fast"));
    assert_eq!(
        bad.status.code(),
        Some(2),
        "an unknown engine is a usage error"
    );
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("fast") && err.contains("closures"), "{err}");
}
