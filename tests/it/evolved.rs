//! The evolved file, assembled in memory: provenance header, `use` lines
//! from where it is written, and a re-check that must pass.

use crate::support::{examples_loader, rendered};
use fsac::evolved::{assemble, use_lines, Found, Place};
use fsac::settings::Settings;
use fsac::sim::Simulation;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// Checks `text` as `name`, runs a small search of its first `evolve` item
/// with `settings`, and gives the check, the run and the best automaton.
fn small_run(
    name: &str,
    text: &str,
    loader: &dyn fsac::source::Loader,
    settings: &Settings,
) -> (
    fsac::check::Checked,
    fsac::evolve::RunResult,
    fsac::fsa::Fsa,
) {
    let checked = fsac::check::check(name, text, loader);
    assert!(!checked.has_errors(), "{}", rendered(&checked));
    let item = &checked.evolve[0];
    let problem = Simulation::from_evolve(checked.program.clone().unwrap(), item).unwrap();
    let stop = AtomicBool::new(false);
    let (run, _) = fsac::evolve::evolve(&problem, settings.clone(), &stop, |_| {}).unwrap();
    let fsa = fsac::evolve::automaton(&problem, &run.best, &item.name);
    (checked, run, fsa)
}

#[test]
fn a_small_search_writes_a_file_that_checks_where_it_is_written() {
    let text = std::fs::read_to_string(examples().join("explore.fsa")).unwrap();
    let settings = Settings {
        population: 10,
        generations: 2,
        trials: 10,
        initial_states: 8,
        ..Settings::default()
    };
    let (checked, run, fsa) = small_run("explore.fsa", &text, &examples_loader(), &settings);
    let item = &checked.evolve[0];

    let locate = |file: &str| Ok(examples().join(file));
    let here = Place {
        dir: examples(),
        root: examples(),
        spec_root: examples(),
        locate: &locate,
    };
    let found = Found {
        fsa: &fsa,
        run: &run,
        settings: &settings,
        spec: Path::new("explore.fsa"),
    };
    let out = assemble(
        &checked,
        item,
        &found,
        &here,
        "explorer-test.fsa",
        &examples_loader(),
    )
    .unwrap();
    assert!(
        out.text
            .starts_with("// Evolved by fsac from explore.fsa (sources sha256 "),
        "{}",
        out.text
    );
    assert!(out.text.contains("use pr2.skills"), "{}", out.text);
    assert!(out.text.contains("use explore.found"), "{}", out.text);
    assert!(!out.recheck.has_errors(), "{}", rendered(&out.recheck));
    let back = out
        .recheck
        .fsas
        .iter()
        .find(|f| f.fsa.name == item.name)
        .expect("the evolved automaton");
    // The same automaton, read back (skill ids are rows of each check's own table).
    let named = |f: &fsac::fsa::Fsa, table: &fsac::check::SkillTable| {
        let skills: Vec<String> = f
            .states
            .iter()
            .map(|s| table.skills[s.skill.0 as usize].name.clone())
            .collect();
        let shape: Vec<_> = f
            .states
            .iter()
            .map(|s| (s.number, s.values.clone(), s.next.clone()))
            .collect();
        (f.start, f.exits.clone(), skills, shape)
    };
    assert_eq!(
        named(&back.fsa, &out.recheck.table),
        named(&fsa, &checked.table)
    );

    // A folder below the project that does not hold the modules reaches
    // them from the project folder (the nearest holding `fsa.toml`).
    let below = Place {
        dir: examples().join("pr2").join("nowhere"),
        root: examples(),
        spec_root: examples(),
        locate: &locate,
    };
    let imports = use_lines(&checked, item, &below, None).unwrap();
    assert_eq!(imports.project, None);
    let modules: Vec<String> = imports.uses.iter().map(|u| u.module.join(".")).collect();
    assert_eq!(modules, ["pr2.skills", "explore"]);

    // A folder outside the project gets a `project` line back to it.
    let outside = Place {
        dir: PathBuf::from("/elsewhere/runs"),
        root: PathBuf::from("/elsewhere/runs"),
        spec_root: examples(),
        locate: &locate,
    };
    let imports = use_lines(&checked, item, &outside, None).unwrap();
    let project = imports.project.expect("a project line");
    assert_eq!(project, format!("../..{}", examples().display()));
    let modules: Vec<String> = imports.uses.iter().map(|u| u.module.join(".")).collect();
    assert_eq!(modules, ["pr2.skills", "explore"]);
}

/// A reward declared in another file than the spec is imported from that
/// file: `use rewards.got`, not `use spec.got` (which does not check, since
/// a `use` does not pass on its file's imports).
#[test]
fn a_reward_from_another_file_is_imported_from_it() {
    let dir = tempfile::tempdir().unwrap();
    crate::support::copy_dir(&examples(), dir.path());
    std::fs::write(
        dir.path().join("rewards.fsa"),
        "reward got = if exit == success { 1.0 } else { 0.0 }\n",
    )
    .unwrap();
    let explore = std::fs::read_to_string(examples().join("explore.fsa")).unwrap();
    let spec = explore
        .replace(
            "reward found = if exit == success { 1.0 } else { 0.0 }",
            "use rewards.got",
        )
        .replace("    reward: found", "    reward: got");
    let loader = crate::support::DirLoader {
        root: dir.path().to_path_buf(),
    };
    let settings = Settings {
        population: 6,
        generations: 1,
        trials: 4,
        initial_states: 4,
        elitism: 1,
        final_candidates: 0,
        ..Settings::default()
    };
    let (checked, run, fsa) = small_run("spec.fsa", &spec, &loader, &settings);
    let item = &checked.evolve[0];
    let root = dir.path().to_path_buf();
    let locate = |file: &str| Ok(root.join(file));
    let place = Place {
        dir: root.clone(),
        root: root.clone(),
        spec_root: root.clone(),
        locate: &locate,
    };
    let found = Found {
        fsa: &fsa,
        run: &run,
        settings: &settings,
        spec: Path::new("spec.fsa"),
    };
    let out = assemble(&checked, item, &found, &place, "out.fsa", &loader).unwrap();
    assert!(out.text.contains("use rewards.got"), "{}", out.text);
    assert!(!out.recheck.has_errors(), "{}", rendered(&out.recheck));
}
