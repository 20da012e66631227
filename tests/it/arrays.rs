//! Arrays of any type and bounded loops (issue 9 items 1 and 2): the specs
//! of `tests/data/arrays/` run trial by trial in both executors, the
//! compiled closures users run and the reference tree walk, which must give
//! the same outcomes, rewards, faults (with their spans) and random draws.

use fsac::diag::Code;
use fsac::evolve::Problem;
use fsac::fsa::SkillId;
use fsac::sim::{Executable, PreparedFsa, Scratch, Simulation, TrialResult};
use std::path::Path;

fn spec(dir: &str, name: &str) -> fsac::check::Checked {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let text = std::fs::read_to_string(root.join(name)).unwrap();
    let checked = fsac::check::check(
        name,
        &text,
        &crate::support::DirLoader {
            root: root.to_path_buf(),
        },
    );
    assert!(
        !checked.has_errors(),
        "{name}: {}",
        crate::support::rendered(&checked)
    );
    checked
}

/// Runs `trials` trials of the spec's one automaton both ways; returns the results.
fn both_ways(name: &str, trials: u64) -> Vec<TrialResult> {
    both_ways_in("tests/data/arrays", name, trials)
}

fn both_ways_in(dir: &str, name: &str, trials: u64) -> Vec<TrialResult> {
    let checked = spec(dir, name);
    let item = &checked.fsas[0];
    let all: Vec<SkillId> = (0..checked.table.skills.len() as u32)
        .map(SkillId)
        .collect();
    let program = checked.program.clone().unwrap();
    let sim =
        Simulation::new(program.clone(), &all, item.reward, item.limit.unwrap_or(30)).unwrap();
    let walked = Executable::walking_the_tree(program);
    let (a, b) = (
        sim.prepare(&item.fsa),
        PreparedFsa::new(&walked, &item.fsa, sim.options()),
    );
    let mut scratch = Scratch::new();
    (0..trials)
        .map(|t| {
            let (mut r1, mut r2) = (fsac::rng::stream(3, &[t]), fsac::rng::stream(3, &[t]));
            let x = a.run_trial(sim.executable(), &mut r1, &mut scratch, None);
            let y = b.run_trial(&walked, &mut r2, &mut scratch, None);
            assert_eq!(x, y, "{name}, trial {t}");
            assert_eq!(r1, r2, "{name}, trial {t}: the streams moved differently");
            x
        })
        .collect()
}

/// Every construct at once: each trial picks the three toys, nearest first,
/// and ends `finished` with 3 held (the reward's integer part).
#[test]
fn every_construct_runs_the_same_both_ways() {
    let results = both_ways("every_construct.fsa", 200);
    for (t, r) in results.iter().enumerate() {
        assert!(r.fault.is_none(), "trial {t}: {:?}", r.fault);
        assert_eq!(r.outcome.transitions, 3, "trial {t}");
        assert_eq!(r.outcome.reward.floor(), 3.0, "trial {t}");
    }
    // The scores depend on the drawn worlds: not all trials are alike.
    assert!(results
        .iter()
        .any(|r| r.outcome.reward != results[0].outcome.reward));
}

/// A computed index past the end and a range past the loop limit are
/// faults with their spans, never panics, the same in both executors.
#[test]
fn array_and_loop_faults_are_trial_faults() {
    let results = both_ways("faults.fsa", 200);
    let code = |c: Code| {
        results
            .iter()
            .filter(|r| r.fault.as_ref().is_some_and(|f| f.code == c))
            .count()
    };
    let (index, long) = (code(Code::IndexOutOfRange), code(Code::LoopTooLong));
    assert!(index > 20 && long > 20, "index {index}, long {long}");
    let ok = results.iter().filter(|r| r.fault.is_none()).count();
    assert_eq!(index + long + ok, results.len());
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arrays/faults.fsa"),
    )
    .unwrap();
    for r in &results {
        if let Some(f) = &r.fault {
            let at = &text[f.span.start as usize..f.span.end as usize];
            match f.code {
                Code::IndexOutOfRange => assert_eq!(at, "which"),
                _ => assert_eq!(at, "0..n"),
            }
        }
    }
}

/// The example beyond the paper (`examples/targets*.fsa`): its baseline and
/// evolved tours run the same both ways, and the evolved one is the better.
#[test]
fn the_targets_example_runs_the_same_both_ways() {
    let rate = |name: &str| {
        let r = both_ways_in("examples", name, 300);
        r.iter().filter(|r| r.outcome.reward == 1.0).count()
    };
    let (base, evolved) = (rate("targets-baseline.fsa"), rate("targets-evolved.fsa"));
    assert!(
        evolved > base && base > 150,
        "baseline {base}, evolved {evolved} of 300"
    );
}

/// Enum values (fields, arrays, a function, `==`/`!=`) and a choice
/// parameter given by a bare variant and by `Side.right`: the same both ways,
/// and the score depends on the drawn width.
#[test]
fn enum_values_run_the_same_both_ways() {
    let results = both_ways("enum_choice.fsa", 50);
    for (t, r) in results.iter().enumerate() {
        assert!(r.fault.is_none(), "trial {t}: {:?}", r.fault);
        assert!(r.outcome.reward > 6.0, "trial {t}: {}", r.outcome.reward);
    }
    assert!(results
        .iter()
        .any(|r| r.outcome.reward != results[0].outcome.reward));
}

/// `count(b)` is how many elements of a `bool[N]` are true (issue 26 item
/// 4): the same both ways, equal to a loop's tally, and an `int`.
#[test]
fn count_counts_the_true_elements_both_ways() {
    let results = both_ways("count.fsa", 300);
    let rewards: Vec<f64> = results.iter().map(|r| r.outcome.reward).collect();
    for (t, r) in rewards.iter().enumerate() {
        assert!(
            r.fract() == 0.0 && (0.0..=5.0).contains(r),
            "trial {t}: {r}"
        );
    }
    assert!(rewards.contains(&0.0) || rewards.contains(&1.0));
    assert!(rewards.contains(&4.0) || rewards.contains(&5.0));
    assert!(rewards.iter().any(|&r| r == 2.0 || r == 3.0));
}
