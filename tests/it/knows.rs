//! The checker says what it knows (issue 26, cases 4 and 5): a search
//! whose skills cannot end an automaton is refused at `fsac check`, before
//! `fsac evolve` writes anything; an assignment through a `for` loop's copy
//! is refused with the index form; `count` counts the true elements.

use crate::support::{code, fsac_command, stderr};
use std::path::Path;

fn fsac(args: &[&str], dir: &Path) -> std::process::Output {
    fsac_command()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("fsac runs")
}

/// Case 4: skills without an `exit` outcome passed `check`, and `evolve`
/// then failed on the file it wrote (`fsa E ->  {`, E0001 in a file the
/// user never wrote). Now `check` says it at the item, with the fix.
#[test]
fn a_search_without_an_exit_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().expect("temp dir");
    let spec = "world W {\n    x: real = uniform(0, 1)\n}\nskill Step -> moved {\n    x = x + 0.1\n    moved\n}\nskill Turn -> turned {\n    turned\n}\nreward r = x\nevolve E {\n    skills: Step, Turn\n    reward: r\n    population: 4\n    generations: 1\n    trials: 2\n    final_trials: 2\n}\n";
    std::fs::write(dir.path().join("e.fsa"), spec).expect("write");
    let out = fsac(&["check", "e.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("E0560"), "{err}");
    assert!(err.contains("e.fsa:12:8"), "at the item's name: {err}");
    assert!(err.contains("give some skill an `exit` outcome"), "{err}");
    let out = fsac(&["evolve", "e.fsa", "-o", "e.evolved.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    assert!(!stderr(&out).contains("E0001"), "{}", stderr(&out));
    assert!(!dir.path().join("e.evolved.fsa").exists());
    // With an exit it checks.
    std::fs::write(
        dir.path().join("e.fsa"),
        spec.replace("-> turned {\n    turned", "-> exit turned {\n    turned"),
    )
    .expect("write");
    let out = fsac(&["check", "e.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

const TOYS: &str = "type Toy { x: real, tidied: bool }\nworld Room {\n    toys: Toy[3] = [Toy(uniform(0, 1), false); 3]\n}\n";

/// Case 5: `for t in toys { t.tidied = true }` checked clean and changed
/// nothing. Now it is E0230 at the assignment, pointing at `toys[i]`.
#[test]
fn assigning_through_a_loop_copy_is_e0230() {
    let dir = tempfile::tempdir().expect("temp dir");
    let spec = format!(
        "{TOYS}skill Tidy -> exit done {{\n    for t in toys {{\n        t.tidied = true\n    }}\n    done\n}}\n"
    );
    std::fs::write(dir.path().join("t.fsa"), &spec).expect("write");
    let out = fsac(&["check", "t.fsa"], dir.path());
    assert_eq!(code(&out), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("E0230") && err.contains("t.fsa:7:9"), "{err}");
    assert!(err.contains("toys[i].tidied = ..."), "{err}");
    // The index form, a copy changed on purpose, and a plain counter are fine.
    let fixed = format!(
        "{TOYS}skill Tidy -> exit done {{\n    for i in 0..len(toys) {{\n        toys[i].tidied = true\n    }}\n    for t in toys {{\n        let c = t\n        c.tidied = false\n    }}\n    done\n}}\n"
    );
    std::fs::write(dir.path().join("t.fsa"), &fixed).expect("write");
    let out = fsac(&["check", "t.fsa"], dir.path());
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}
