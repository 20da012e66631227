//! The checker on data: every `tests/data/check/*.fsa` is checked and its
//! diagnostics snapshotted beside it; `ok_*` files must check cleanly and
//! every other file must produce the code named on its first line.

use fsac::check::{check, render_table, Checked};
use fsac::diag::code::Code;
use fsac::diag::render::{render_all, RenderOptions};
use fsac::source::Loader;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::support::{codes, normalise, rendered, DirLoader};

/// Files given in the test itself.
struct MapLoader(BTreeMap<&'static str, &'static str>);

impl Loader for MapLoader {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let dir = Path::new(relative_to).parent().unwrap_or(Path::new(""));
        let name = normalise(&dir.join(path));
        self.0
            .get(name.as_str())
            .map(|t| (name.clone(), t.to_string()))
            .ok_or_else(|| format!("{name}: no such file"))
    }
}

fn data_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/check")
}

fn check_path(root: &Path, name: &str) -> Checked {
    let text = std::fs::read_to_string(root.join(name)).expect("test input is readable");
    check(
        name,
        &text,
        &DirLoader {
            root: root.to_path_buf(),
        },
    )
}

/// The codes named on a bad input's first line: `// expect: E0101 W0101`.
fn expected_codes(text: &str) -> Vec<String> {
    let first = text.lines().next().unwrap_or("");
    first
        .strip_prefix("// expect:")
        .map(|rest| rest.split_whitespace().map(String::from).collect())
        .unwrap_or_default()
}

fn snapshot_check(root: &Path, name: &str, snap_dir: &Path, snap_name: &str) {
    let checked = check_path(root, name);
    let text = std::fs::read_to_string(root.join(name)).unwrap_or_default();
    let file = Path::new(name)
        .file_name()
        .and_then(|f| f.to_str())
        .unwrap_or(name);
    if file.starts_with("ok_") || name.contains("/ok_") {
        assert!(
            checked.diagnostics.is_empty(),
            "{name} should check cleanly:\n{}",
            rendered(&checked)
        );
        assert!(checked.program.is_some(), "{name} should lower");
    } else {
        let want = expected_codes(&text);
        assert!(
            !want.is_empty(),
            "{name}: the first line must name the expected codes (`// expect: E0101`)"
        );
        for code in &want {
            assert!(
                codes(&checked).contains(&code.as_str()),
                "{name}: expected {code}, got:\n{}",
                rendered(&checked)
            );
        }
        if checked.has_errors() {
            assert!(
                checked.program.is_none(),
                "{name}: a program with errors must not lower"
            );
        }
    }
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(snap_dir);
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.bind(|| {
        insta::assert_snapshot!(
            snap_name,
            format!("SOURCE\n{text}\nDIAGNOSTICS\n{}\n", rendered(&checked))
        );
    });
}

/// The `.fsa` files directly in `dir` (or the `main.fsa` of each subdirectory), sorted.
fn inputs(dir: &Path, entries_in_subdirs: bool) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .expect("test data directory exists")
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let path = e.path();
            if entries_in_subdirs {
                path.join("main.fsa")
                    .exists()
                    .then(|| format!("{name}/main.fsa"))
            } else {
                (path.is_file() && name.ends_with(".fsa")).then_some(name)
            }
        })
        .collect();
    out.sort();
    out
}

#[test]
fn single_files() {
    let root = data_root();
    let names = inputs(&root, false);
    assert!(
        names.len() >= 40,
        "expected the full set of inputs, found {}",
        names.len()
    );
    for name in names {
        let stem = name.trim_end_matches(".fsa").to_string();
        snapshot_check(&root, &name, &root.join("snapshots"), &stem);
    }
}

/// Each directory of `tests/data/check/multi/` is one program; `main.fsa` is the entry.
#[test]
fn multi_file() {
    let root = data_root().join("multi");
    for name in inputs(&root, true) {
        let case = name.trim_end_matches("/main.fsa").to_string();
        snapshot_check(&root, &name, &root.join("snapshots"), &case);
    }
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// Every `.fsa` file below `dir`, relative to it, sorted.
fn fsa_files(dir: &Path, prefix: &str, out: &mut Vec<String>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("directory exists")
        .filter_map(|e| e.ok())
        .collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = format!("{prefix}{}", e.file_name().to_string_lossy());
        if e.path().is_dir() {
            fsa_files(&e.path(), &format!("{name}/"), out);
        } else if name.ends_with(".fsa") {
            out.push(name);
        }
    }
}

#[test]
fn examples_check_cleanly() {
    let mut names = Vec::new();
    fsa_files(&examples(), "", &mut names);
    assert!(names.contains(&"explore.fsa".to_string()));
    for name in names {
        let checked = check_path(&examples(), &name);
        assert!(
            checked.diagnostics.is_empty(),
            "{name}:\n{}",
            rendered(&checked)
        );
        assert!(checked.program.is_some(), "{name} lowers");
    }
}

#[test]
fn stdlib_checks_cleanly() {
    let text = fsac::stdlib::module("geometry").expect("std.geometry is embedded");
    let checked = check("std/geometry.fsa", text, &MapLoader(BTreeMap::new()));
    assert!(checked.diagnostics.is_empty(), "{}", rendered(&checked));
}

#[test]
fn exploration_skill_table() {
    let checked = check_path(&examples(), "explore.fsa");
    assert!(checked.diagnostics.is_empty(), "{}", rendered(&checked));
    let names: Vec<&str> = checked
        .table
        .skills
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(names, ["NeuralNetwork", "RobotMove", "ExitSuccess"]);
    assert_eq!(checked.table.skills[0].genes, 21);
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(data_root().join("snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| {
        insta::assert_snapshot!("table_explore", render_table(&checked.table));
        insta::assert_json_snapshot!("table_explore_json", checked.table);
    });
}

#[test]
fn every_code_has_a_page() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/errors");
    let missing: Vec<&str> = Code::ALL
        .iter()
        .map(|c| c.as_str())
        .filter(|c| !docs.join(format!("{c}.md")).exists())
        .collect();
    assert!(
        missing.is_empty(),
        "codes without a page in docs/errors/: {missing:?}"
    );
}

#[test]
fn map_loader_cycle_and_missing() {
    let files = MapLoader(BTreeMap::from([
        ("a.fsa", "use b.X\nconst Y: real = 1\n"),
        ("b.fsa", "use a.Y\nconst X: real = 2\n"),
    ]));
    let checked = check(
        "main.fsa",
        "use a.Y\nuse nowhere.Z\nconst W: real = Y\n",
        &files,
    );
    let codes = codes(&checked);
    assert!(codes.contains(&"E0104"), "{codes:?}");
    assert!(codes.contains(&"E0103"), "{codes:?}");
}

/// The lowered program of a small world with vector fields, as the interpreter sees it.
#[test]
fn lowered_ir() {
    let checked = check_path(&data_root(), "ok_world_vectors.fsa");
    let program = checked.program.expect("lowers");
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(data_root().join("snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    // Spans are for fault messages; leaving them out keeps the snapshot about the IR.
    settings.add_filter(r"\n\s*span: Span \{\n\s*source: SourceId\(\n\s*\d+,\n\s*\),\n\s*start: \d+,\n\s*end: \d+,\n\s*\},", "");
    settings.bind(|| {
        insta::assert_snapshot!(
            "ir_world_vectors",
            format!(
                "{:#?}\n{:#?}\n{:?}",
                program.world, program.skills, program.outcomes
            )
        );
    });
}

/// The exploration program: layout, parameters and outcome ids the interpreter relies on.
#[test]
fn exploration_program() {
    use fsac::check::ir::{ExprKind, SkillImpl};
    use fsac::fsa::ParamKind;
    let checked = check_path(&data_root(), "ok_exploration.fsa");
    assert!(checked.diagnostics.is_empty(), "{}", rendered(&checked));
    let program = checked.program.expect("lowers");
    // size_x, size_y, room (6), table (6), robot (3), seen
    assert_eq!(program.world.width, 1 + 1 + 6 + 6 + 3 + 1);
    assert_eq!(program.world.layout[2].name, "room.x");
    assert_eq!(program.world.rejects.len(), 1);
    let outcome = |name: &str| program.outcomes.iter().position(|o| o == name);
    assert!(outcome("timeout").is_some() && outcome("fault").is_some());
    let nn = &program.skills[0];
    assert_eq!(
        nn.params[0].kind,
        ParamKind::Ctrnn {
            inputs: 3,
            outputs: 3,
            hidden: 0,
            lo: -3.0,
            hi: 3.0
        }
    );
    assert_eq!(nn.params[0].kind.n_genes(), 21);
    assert_eq!(nn.reads, nn.writes);
    let exit = &program.skills[2];
    assert_eq!(exit.exits.len(), 1);
    assert_eq!(program.outcomes[exit.exits[0].0 as usize], "success");
    assert_eq!(program.outcomes[exit.wired[0].0 as usize], "failure");
    let SkillImpl::Body(body) = &nn.body else {
        panic!("a body")
    };
    let settles = format!("{body:?}");
    assert!(settles.contains("Settle { param: 0"), "{settles}");
    assert!(matches!(program.rewards[0].body.kind, ExprKind::If { .. }));
    // The automaton: states in source order, skills by table index, values as written.
    let fsa = &checked.fsas[0];
    assert_eq!(fsa.limit, Some(30));
    assert_eq!(fsa.reward, Some(0));
    let states: Vec<(u32, u32, usize)> = fsa
        .fsa
        .states
        .iter()
        .map(|s| (s.number, s.skill.0, s.values.len()))
        .collect();
    assert_eq!(states, [(17, 0, 21), (88, 1, 0), (57, 2, 0)]);
    assert_eq!(
        fsa.fsa.states[1].next,
        [fsac::fsa::Target::State(2), fsac::fsa::Target::Exit(1)]
    );
    let evolve = &checked.evolve[0];
    assert_eq!(evolve.skills.len(), 3);
    assert_eq!(evolve.world.as_deref(), Some("Room"));
    assert_eq!(evolve.settings.population, 200);
    assert!(evolve.given.iter().any(|k| k == "population"));
}

/// Input at the parser's nesting limits is checked without exhausting the stack.
#[test]
fn deep_input_is_checked() {
    let n = fsac::syntax::MAX_NESTING - 1;
    let cases = [
        format!("const X: real = {}1{}", "(".repeat(n), ")".repeat(n)),
        format!("const X: real = 1{}", " + 1".repeat(200)),
        format!("const X: real = {}1", "-".repeat(200)),
        format!(
            "fn f(a: bool) -> real {{ if a {{ 1 }}{} else {{ 2 }} }}",
            " else if a { 1 }".repeat(200)
        ),
        format!("const X: real = {}1{}", "[".repeat(n), "]".repeat(n)),
    ];
    for text in cases {
        let parsed = fsac::syntax::parse(fsac::source::SourceId(0), &text);
        if !parsed.diagnostics.is_empty() {
            continue;
        }
        let checked = check("deep.fsa", &text, &MapLoader(BTreeMap::new()));
        assert!(checked.diagnostics.len() <= 1, "{}", rendered(&checked));
    }
}

/// The fenced blocks of a page tagged exactly `fsa`, in order.
fn fsa_blocks(page: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current: Option<String> = None;
    for line in page.lines() {
        match (&mut current, line.trim_end()) {
            (None, "```fsa") => current = Some(String::new()),
            (Some(block), "```") => {
                out.push(std::mem::take(block));
                current = None;
            }
            (Some(block), l) => {
                block.push_str(l);
                block.push('\n');
            }
            _ => {}
        }
    }
    out
}

/// Each checker page's first example produces its code; the examples under `## Fix` check without errors.
#[test]
fn error_pages_examples() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/errors");
    for code in Code::ALL.iter().map(|c| c.as_str()) {
        let owned =
            matches!(&code[..3], "E01" | "E02" | "E03" | "E04" | "E05") || code.starts_with('W');
        let Ok(page) = std::fs::read_to_string(docs.join(format!("{code}.md"))) else {
            continue;
        };
        if !owned {
            continue;
        }
        let (wrong, fixes) = match page.split_once("## Fix") {
            Some((a, b)) => (fsa_blocks(a), fsa_blocks(b)),
            None => (fsa_blocks(&page), Vec::new()),
        };
        let loader = MapLoader(BTreeMap::new());
        if let Some(example) = wrong.first() {
            let checked = check("example.fsa", example, &loader);
            assert!(
                codes(&checked).contains(&code),
                "{code}: the example gives\n{}",
                rendered(&checked)
            );
        }
        for fix in fixes {
            let checked = check("fix.fsa", &fix, &loader);
            assert!(
                !checked.has_errors(),
                "{code}: the fix gives\n{}",
                rendered(&checked)
            );
        }
    }
}

/// Automata and builtins in the table: an imported automaton (whose states use a skill not
/// imported here) is a skill with its outcomes wired and its states' slots.
#[test]
fn table_with_automata() {
    let root = data_root().join("multi");
    let checked = check_path(&root, "imported_fsa/main.fsa");
    assert!(!checked.has_errors(), "{}", rendered(&checked));
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(data_root().join("snapshots"));
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| insta::assert_snapshot!("table_automata", render_table(&checked.table)));
    let program = checked.program.expect("lowers");
    let kinds: Vec<String> = program
        .skills
        .iter()
        .map(|s| match s.body {
            fsac::check::ir::SkillImpl::Body(_) => format!("{}: body", s.name),
            fsac::check::ir::SkillImpl::Automaton(i) => format!("{}: automaton {i}", s.name),
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "Inner: automaton 0",
            "Done: body",
            "Outer: automaton 1",
            "Pause: body",
            "Write: body"
        ]
    );
    assert_eq!(
        checked
            .fsas
            .iter()
            .map(|f| f.fsa.name.as_str())
            .collect::<Vec<_>>(),
        ["Inner", "Outer"]
    );
}

/// Splits text into identifiers, numbers and single other characters, keeping everything.
fn tokens(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        let mut tok = c.to_string();
        let word = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.';
        if c.is_ascii_alphanumeric() || c == '_' {
            while let Some(&n) = chars.peek() {
                // `.` continues a number (`1.5`) but not a name (`a.b`).
                if word(n) && (n != '.' || c.is_ascii_digit()) {
                    tok.push(n);
                    chars.next();
                } else {
                    break;
                }
            }
        }
        out.push(tok);
    }
    out
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 200, ..Default::default() })]

    /// Replacing names and numbers of good programs by others never makes the checker
    /// panic, and a program is produced exactly when there is no error.
    #[test]
    fn mutated_programs_never_panic(
        file in 0usize..7,
        edits in proptest::collection::vec((0usize..10_000, 0usize..10_000), 1..6),
    ) {
        let inputs = [
            (data_root(), "ok_exploration.fsa"),
            (data_root(), "ok_locals_and_shadowing.fsa"),
            (data_root(), "ok_model.fsa"),
            (data_root(), "ok_world_vectors.fsa"),
            (examples(), "figure2.fsa"),
            (examples(), "pr2/skills.fsa"),
            (examples(), "pr2/world.fsa"),
        ];
        let (root, name) = &inputs[file];
        let text = std::fs::read_to_string(root.join(name)).expect("readable");
        let mut toks = tokens(&text);
        let words: Vec<String> = toks.iter().filter(|t| t.starts_with(|c: char| c.is_ascii_alphabetic())).cloned().collect();
        let numbers = ["0", "1", "3", "0.5", "2.5", "100000000000", "1e300", "4294967296"];
        let spots: Vec<usize> = (0..toks.len()).filter(|&i| toks[i].starts_with(|c: char| c.is_ascii_alphanumeric())).collect();
        for (at, with) in edits {
            let i = spots[at % spots.len()];
            toks[i] = if toks[i].starts_with(|c: char| c.is_ascii_digit()) {
                numbers[with % numbers.len()].to_string()
            } else {
                words[with % words.len()].clone()
            };
        }
        let mutated: String = toks.concat();
        let checked = check(name, &mutated, &DirLoader { root: root.clone() });
        proptest::prop_assert_eq!(checked.program.is_some(), !checked.has_errors());
        let _ = render_all(&checked.diagnostics, &checked.sources, RenderOptions { color: false, width: 100 });
        // Whatever the mutation made of the program, its automata run the
        // same walking the tree and as compiled closures (faults included).
        if let Some(program) = &checked.program {
            use fsac::sim::{Executable, PreparedFsa, RunOptions};
            let walked = Executable::walking_the_tree(program.clone());
            let compiled = Executable::new(program.clone());
            for f in &checked.fsas {
                let options = RunOptions { limit: f.limit.unwrap_or(30).min(60), reward: f.reward };
                let run = |exe: &Executable, t: u64| {
                    PreparedFsa::new(exe, &f.fsa, options)
                        .run_trial(exe, &mut fsac::rng::stream(t, &[]), &mut fsac::sim::Scratch::new(), None)
                };
                for t in 0..3 {
                    proptest::prop_assert_eq!(run(&walked, t), run(&compiled, t));
                }
            }
        }
    }
}

/// An automaton in the shape of its states, independent of their order:
/// number → (skill, values, targets by state number or exit name).
fn by_number(fsa: &fsac::fsa::Fsa) -> BTreeMap<u32, (u32, Vec<f64>, Vec<String>)> {
    use fsac::fsa::Target;
    fsa.states
        .iter()
        .map(|s| {
            let next = s
                .next
                .iter()
                .map(|t| match t {
                    Target::State(i) => format!("state {}", fsa.states[*i as usize].number),
                    Target::Exit(i) => format!("exit {}", fsa.exits[*i as usize]),
                })
                .collect();
            (s.number, (s.skill.0, s.values.clone(), next))
        })
        .collect()
}

/// Emitting a checked automaton as source and checking that source gives the same automaton.
#[test]
fn emitted_automata_check_back_to_the_same() {
    use fsac::fsa::emit::{to_syntax, EmitOptions, UseLine};
    let checked = check_path(&examples(), "figure2.fsa");
    assert!(checked.diagnostics.is_empty(), "{}", rendered(&checked));
    let original = &checked
        .fsas
        .iter()
        .find(|f| f.fsa.name == "Figure2")
        .expect("checked")
        .fsa;
    let shapes = checked.table.signatures();
    let options = EmitOptions {
        project: None,
        uses: vec![UseLine {
            module: vec!["pr2".into(), "skills".into()],
            names: vec![
                "NeuralNetwork".into(),
                "RobotMove".into(),
                "ExitSuccess".into(),
            ],
        }],
        limit: Some(30),
        reward: None,
        success: Vec::new(),
        satisfies: Vec::new(),
    };
    let text = fsac::syntax::print(&to_syntax(original, &shapes, &options));
    let again = check("emitted.fsa", &text, &DirLoader { root: examples() });
    assert!(again.diagnostics.is_empty(), "{text}\n{}", rendered(&again));
    let back = &again.fsas[0];
    assert_eq!(back.limit, Some(30));
    assert_eq!(by_number(&back.fsa), by_number(original));
    assert_eq!(
        back.fsa.states[back.fsa.start as usize].number,
        original.states[original.start as usize].number
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 64, ..Default::default() })]

    /// Random automata over the exploration skills survive emit, print and check unchanged.
    #[test]
    fn random_automata_round_trip(
        states in proptest::collection::vec(
            (0u32..3, proptest::collection::vec(0.0f64..=1.0, 21), proptest::collection::vec(0u32..12, 2)),
            1..8,
        ),
        start in 0usize..8,
    ) {
        use fsac::fsa::emit::{to_syntax, EmitOptions, UseLine};
        use fsac::fsa::{Fsa, SkillId, State, Target};
        let table = check_path(&examples(), "pr2/skills.fsa").table;
        let shapes = table.signatures();
        let n = states.len() as u32;
        let fsa = Fsa {
            name: "Random".into(),
            exits: vec!["success".into(), "failure".into()],
            start: (start % states.len()) as u32,
            states: states
                .iter()
                .enumerate()
                .map(|(i, (skill, genes, targets))| {
                    let row = &table.skills[*skill as usize];
                    State {
                        number: 3 * i as u32 + 1,
                        skill: SkillId(*skill),
                        values: shapes[*skill as usize].decode(&genes[..row.genes]),
                        next: targets[..row.wired.len()]
                            .iter()
                            .map(|t| if *t < n { Target::State(*t) } else { Target::Exit(t % 2) })
                            .collect(),
                        name: None,
                    }
                })
                .collect(),
        };
        let options = EmitOptions {
            project: None,
            uses: vec![UseLine { module: vec!["pr2".into(), "skills".into()], names: table.skills.iter().map(|s| s.name.clone()).collect() }],
            limit: None,
            reward: None,
            success: Vec::new(),
            satisfies: Vec::new(),
        };
        let text = fsac::syntax::print(&to_syntax(&fsa, &shapes, &options));
        let checked = check("emitted.fsa", &text, &DirLoader { root: examples() });
        proptest::prop_assert!(!checked.has_errors(), "{}\n{}", text, rendered(&checked));
        let back = &checked.fsas[0].fsa;
        proptest::prop_assert_eq!(by_number(back), by_number(&fsa));
        proptest::prop_assert_eq!(back.states[back.start as usize].number, fsa.states[fsa.start as usize].number);
    }
}

/// Reads from the first root that has the file.
struct ChainLoader(Vec<DirLoader>);

impl Loader for ChainLoader {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let mut last = Err(format!("{path}: no loader"));
        for l in &self.0 {
            last = l.load(relative_to, path);
            if last.is_ok() {
                break;
            }
        }
        last
    }
}

/// The shape of the paper's second experiment: an evolved automaton reused as a skill,
/// a larger network writing a new slot, and a model deciding the exit.
#[test]
fn pregrasp_spec_checks() {
    let text = r#"
use pr2.world.Room
use std.geometry.{in_robot_frame, bearing}
use figure2.Figure2

model reachable = rbf_classifier(data: "data/reachability.csv", inputs: 5, classes: 3, centers: 2, train: 2, validate: 1)

slot goal: real[4]

skill Approach(brain: ctrnn(inputs: 6, outputs: 4, hidden: 3, weights: -4..4)) writes goal -> success | failure {
    if !seen {
        return failure
    }
    goal = brain.settle([object.x, object.y, table.x, table.y, table.w, table.l], steps: 30)
    success
}

skill Reach -> exit success | failure {
    let o = in_robot_frame(robot, object.x, object.y, object.z)
    if reachable.classify([o[0], o[1], o[2], bearing(robot, object.x, object.y), torso]) != 0 { success } else { failure }
}

reward grasp = if exit == success { 1.0 } else { 0.0 }

evolve PreGrasp {
    world: Room
    skills: Figure2, Approach, Reach
    reward: grasp
    generations: 2300
}
"#;
    let loader = ChainLoader(vec![
        DirLoader { root: examples() },
        DirLoader { root: data_root() },
    ]);
    let checked = check("pregrasp.fsa", text, &loader);
    assert!(checked.diagnostics.is_empty(), "{}", rendered(&checked));
    let names: Vec<&str> = checked
        .table
        .skills
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "Figure2",
            "Approach",
            "Reach",
            "NeuralNetwork",
            "RobotMove",
            "ExitSuccess"
        ]
    );
    let approach = &checked.table.skills[1];
    // (N - I) * N + (H + O) with N = 13, I = 6, H = 3, O = 4
    assert_eq!(approach.genes, 7 * 13 + 7);
    assert_eq!(
        checked.table.skills[0].origin,
        fsac::check::Origin::Automaton
    );
    assert_eq!(checked.table.skills[0].writes.len(), 1);
    let evolve = &checked.evolve[0];
    assert_eq!(
        evolve.skills.iter().map(|s| s.0).collect::<Vec<_>>(),
        [0, 1, 2]
    );
    assert!(checked.program.is_some());
}

/// Issue 13: records that each hold two of the previous one. Before the
/// bound, N = 20 took 6.7 s and 628 MB and N = 30 ran out of memory (the
/// world's layout was built with one entry per number); now the sizes are
/// added up from the types and N = 30 is reported at once, on T17.
#[test]
fn doubling_records_are_bounded_fast() {
    let doubling = |n: usize| {
        let mut text = String::from("type T0 { x: real }\n");
        for i in 1..=n {
            text.push_str(&format!("type T{i} {{ a: T{}, b: T{} }}\n", i - 1, i - 1));
        }
        text.push_str(&format!(
            "fn make(t: T{n}) -> T{n} {{ t }}\nworld W {{\n    big: real = 0\n}}\nslot s: T{n}\n"
        ));
        text
    };
    let loader = MapLoader(BTreeMap::new());
    let start = std::time::Instant::now();
    let checked = check("wide.fsa", &doubling(30), &loader);
    assert!(
        start.elapsed() < std::time::Duration::from_secs(1),
        "took {:?}",
        start.elapsed()
    );
    let wide: Vec<_> = checked
        .diagnostics
        .iter()
        .filter(|d| d.code == Code::ValueTooWide)
        .collect();
    assert_eq!(wide.len(), 1, "{}", rendered(&checked));
    assert!(wide[0].message.contains("`T17`"), "{}", rendered(&checked));
    assert_eq!(
        codes(&checked),
        vec!["E0217"],
        "what uses T17 is not reported again"
    );
    // T16 is 2^16 = 65,536 numbers: exactly the largest value.
    let at_limit = check("wide.fsa", &doubling(16), &loader);
    assert!(!at_limit.has_errors(), "{}", rendered(&at_limit));
    let slot = &at_limit.program.as_ref().unwrap().slots[0];
    assert_eq!(slot.width, fsac::check::limits::MAX_VALUE_WIDTH);
}

/// A vector literal is a value too: at most `MAX_VALUE_WIDTH` elements.
#[test]
fn vector_literal_is_bounded() {
    let max = fsac::check::limits::MAX_VALUE_WIDTH as usize;
    let literal = |n: usize| format!("const V = [{}]\n", vec!["0"; n].join(", "));
    let loader = MapLoader(BTreeMap::new());
    let ok = check("v.fsa", &literal(max), &loader);
    assert!(!ok.has_errors(), "{}", rendered(&ok));
    let over = check("v.fsa", &literal(max + 1), &loader);
    assert_eq!(codes(&over), vec!["E0217"], "{}", rendered(&over));
}

/// `limit N` stops where the `max_transitions` setting does (read from the
/// settings table, not written twice).
#[test]
fn limit_bound_is_the_max_transitions_bound() {
    let Some(fsac::settings::SettingKind::Int { max, .. }) =
        fsac::settings::setting_info("max_transitions").map(|s| s.kind)
    else {
        panic!("max_transitions is a whole-number setting");
    };
    assert_eq!(i64::from(fsac::check::limits::max_limit()), max);
    let spec = |n: i64| {
        format!(
            "skill Stop -> exit done {{\n    done\n}}\nfsa Walk -> done {{\n    start Stop_1\n    limit {n}\n    state Stop_1 = Stop {{}}\n}}\n"
        )
    };
    let loader = MapLoader(BTreeMap::new());
    let ok = check("l.fsa", &spec(max), &loader);
    assert!(!ok.has_errors(), "{}", rendered(&ok));
    assert_eq!(ok.fsas[0].limit, Some(max as u32));
    let over = check("l.fsa", &spec(max + 1), &loader);
    assert_eq!(codes(&over), vec!["E0412"], "{}", rendered(&over));
}

/// The depth the checker accepts is the one the interpreter runs: an
/// automaton `MAX_NESTING` deep runs to its end, one level more is E0414
/// (before, it checked and then faulted with E0608 in every trial).
#[test]
fn nesting_bound_is_the_interpreters() {
    assert_eq!(fsac::sim::MAX_NESTING, fsac::check::limits::MAX_NESTING);
    let chain = |n: u32| {
        let mut text = String::from(
            "skill Stop -> exit done {\n    done\n}\nfsa A0 -> done {\n    start Stop_1\n    state Stop_1 = Stop {}\n}\n",
        );
        for i in 1..=n {
            text.push_str(&format!(
                "fsa A{i} -> done {{\n    start A{p}_1\n    state A{p}_1 = A{p} {{\n        done -> exit done\n    }}\n}}\n",
                p = i - 1
            ));
        }
        text
    };
    let loader = MapLoader(BTreeMap::new());
    let deepest = fsac::check::limits::MAX_NESTING;
    let ok = check("n.fsa", &chain(deepest), &loader);
    assert!(!ok.has_errors(), "{}", rendered(&ok));
    let program = ok.program.clone().unwrap();
    let top = ok
        .fsas
        .iter()
        .find(|f| f.fsa.name == format!("A{deepest}"))
        .unwrap();
    let options = fsac::sim::RunOptions {
        limit: 100,
        reward: None,
    };
    let r = crate::support::run_trial(
        &program,
        &top.fsa,
        options,
        &mut fsac::rng::stream(1, &[]),
        None,
    );
    assert!(r.fault.is_none(), "{:?}", r.fault);
    let over = check("n.fsa", &chain(50), &loader);
    assert_eq!(codes(&over), vec!["E0414"], "{}", rendered(&over));
}

/// True if `text` holds a character a terminal could act on (C0 but tab and
/// line feed, DEL, C1).
fn has_control(text: &str) -> bool {
    text.chars()
        .any(|c| (c.is_control() && c != '\n' && c != '\t') || c == '\u{7f}')
}

/// ANSI colour, an OSC title sequence and a C1 CSI in a source must reach
/// neither the terminal nor a JSON consumer raw; labels after them on the
/// same line still point at their code.
#[test]
fn control_characters_are_escaped() {
    let text = "const T = \"\u{1b}[31m\u{1b}]0;pwned\u{7}\u{9b}2J\" + nope\nmodel m = rbf_classifier(inputs: 1, classes: 2, data: \"a\u{1b}[2Jb.csv\")\n";
    let checked = check("esc.fsa", text, &MapLoader(BTreeMap::new()));
    let out = rendered(&checked);
    assert!(!has_control(&out), "{out:?}");
    assert!(out.contains("[esc.fsa:1:34]"), "{out}");
    // Messages and notes quote the source too.
    assert!(out.contains("cannot read model data `a␛[2Jb.csv`"), "{out}");
    assert!(out.contains("␛[31m␛]0;pwned␇\u{fffd}2J"), "{out}");
    // `nope` is in column 31 (characters) and the underline starts below it.
    let lines: Vec<&str> = out.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.contains("not defined here"))
        .expect("the unknown name is labelled");
    let (line, under) = (lines[at - 2], lines[at - 1]);
    let col = |s: &str, pat: &str| s.find(pat).map(|b| s[..b].chars().count());
    assert_eq!(col(line, "nope"), col(under, "──"), "{out}");
    for d in &checked.diagnostics {
        let json = fsac::diag::render::to_json(d, &checked.sources);
        let line = serde_json::to_string(&json).expect("serialises");
        assert!(!has_control(&line), "{line:?}");
        assert!(!line.contains("\\u001b"), "{line}");
    }
    let json = fsac::diag::render::to_json(&checked.diagnostics[2], &checked.sources);
    assert_eq!(json.message, "cannot read model data `a␛[2Jb.csv`");
}
