//! Evolved parameters in units (issue 9 item 4): the committed examples,
//! re-emitted with values instead of genes, score what they scored before;
//! emitted values read back bit for bit, and score the same trials.

use crate::support::{examples_loader, fsac_bin, rendered, root, stdout};
use fsac::fsa::emit::{to_syntax, EmitOptions};
use fsac::fsa::Fsa;
use fsac::sim::Simulation;

/// `fsac eval FILE --trials 300 --seed 11`, as the gene form of each file
/// gave before it was re-emitted in units (successes, timeouts, faults,
/// mean transitions, recorded with the binary of `22430ec`).
#[test]
fn re_emitted_examples_score_as_before() {
    let before: [(&str, u64, u64, u64, f64); 3] = [
        ("explorer.fsa", 286, 14, 0, 10.603333333333333),
        ("pregrasp-evolved.fsa", 281, 19, 0, 20.923333333333332),
        ("figure2.fsa", 7, 293, 0, 29.393333333333334),
    ];
    for (file, successes, timeouts, faults, transitions) in before {
        let out = fsac_bin(
            &[
                "eval",
                &format!("examples/{file}"),
                "--trials",
                "300",
                "--seed",
                "11",
                "--format",
                "json",
            ],
            &root(),
        );
        let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json");
        let got = (
            json["successes"].as_u64(),
            json["timeouts"].as_u64(),
            json["faults"].as_u64(),
            json["mean_transitions"].as_f64(),
        );
        assert_eq!(
            got,
            (
                Some(successes),
                Some(timeouts),
                Some(faults),
                Some(transitions)
            ),
            "{file}"
        );
    }
}

/// The automaton of `name` in examples/ and the signatures of its skills.
fn example(name: &str) -> (fsac::check::Checked, Fsa) {
    let text = std::fs::read_to_string(root().join("examples").join(name)).unwrap();
    let checked = fsac::check::check(name, &text, &examples_loader());
    assert!(!checked.has_errors(), "{}", rendered(&checked));
    let fsa = checked.fsas.last().expect("an automaton").fsa.clone();
    (checked, fsa)
}

/// Emits `fsa` with `uses`, checks the text beside the examples and gives
/// its automaton back.
fn round_trip(fsa: &Fsa, checked: &fsac::check::Checked, uses: &str) -> Fsa {
    let sigs = checked.table.signatures();
    let body = fsac::syntax::print(&to_syntax(fsa, &sigs, &EmitOptions::default()));
    let text = format!("{uses}\n{body}");
    let again = fsac::check::check("again.fsa", &text, &examples_loader());
    assert!(!again.has_errors(), "{text}\n{}", rendered(&again));
    again.fsas.last().expect("an automaton").fsa.clone()
}

#[test]
fn emitted_values_read_back_bit_for_bit() {
    let (checked, fsa) = example("explorer.fsa");
    let back = round_trip(
        &fsa,
        &checked,
        "use pr2.skills.{NeuralNetwork, RobotMove, ExitSuccess}",
    );
    let bits = |f: &Fsa| -> Vec<Vec<u64>> {
        f.states
            .iter()
            .map(|s| s.values.iter().map(|v| v.to_bits()).collect())
            .collect()
    };
    assert_eq!(bits(&back), bits(&fsa));
    // And the values are in units: the network's weights span -3..3.
    let all: Vec<f64> = fsa.states.iter().flat_map(|s| s.values.clone()).collect();
    assert!(all.iter().any(|v| *v < 0.0) && all.iter().all(|v| (-3.0..=3.0).contains(v)));
}

/// The evolved file of a small search holds the values the search scored:
/// its trials, replayed from the file, give the search's own evaluation.
#[test]
fn an_evolved_file_replays_the_searched_scores() {
    use fsac::evolve::{run_trials, Problem};
    let text = std::fs::read_to_string(root().join("examples/explore.fsa")).unwrap();
    let checked = fsac::check::check("explore.fsa", &text, &examples_loader());
    let item = &checked.evolve[0];
    let problem = Simulation::from_evolve(checked.program.clone().unwrap(), item).unwrap();
    let shape = fsac::evolve::genome::Shape::from_skills(problem.skills());
    let settings = fsac::settings::Settings::default();
    let mut rng = fsac::rng::stream(5, &[]);
    for _ in 0..4 {
        let genome = fsac::evolve::operators::random_genome(&shape, 8, &settings, &mut rng);
        let fsa = genome.to_fsa("Explorer", &shape, problem.exits());
        let back = round_trip(
            &fsa,
            &checked,
            "use pr2.skills.{NeuralNetwork, RobotMove, ExitSuccess}",
        );
        let score = |f: &Fsa| {
            let e = run_trials(&problem, &problem.prepare(f), 40, |t| {
                fsac::rng::stream(3, &[t])
            });
            (
                e.successes,
                e.timeouts,
                e.faults,
                e.mean_reward.to_bits(),
                e.mean_transitions.to_bits(),
            )
        };
        assert_eq!(score(&back), score(&fsa));
    }
}

/// A spec with a skill of every parameter kind, for the property below.
const EVERY_KIND: &str = r#"
world W {
    x: real = uniform(0, 1)
    k: int = 0
}

reward hit = if exit == success { 1.0 } else { 0.0 }

skill Try(
    size: real in -0.1..0.8,
    bias: real[2] in -1..1,
    count: int in -2..6,
    flag: bool,
    brain: ctrnn(inputs: 1, outputs: 1, hidden: 1, weights: -3..3),
) -> again | exit success | exit failure {
    k = count
    let y = brain.settle([x], steps: 3)
    if flag && y[0] + bias[1] * 0.1 > size { success } else if k > 0 { again } else { failure }
}

enum Side { left, right, straight }

skill Flip(on: bool, level: int in 0..2, side: Side) -> again | exit failure {
    if on && level == 2 || side == Side.straight && k > 1 { failure } else { again }
}

evolve EveryKind {
    world: W
    skills: Try, Flip
    reward: hit
}
"#;

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..Default::default() })]

    /// Random genomes (and their mutants) over every parameter kind: the
    /// automaton emitted, printed and checked back holds the same values bit
    /// for bit and scores the same trials.
    #[test]
    fn every_kind_round_trips_through_the_file(seed in 0u64..1_000_000, mutations in 0usize..4) {
        use fsac::evolve::{operators, run_trials, Problem};
        let checked = fsac::check::check("kinds.fsa", EVERY_KIND, &examples_loader());
        proptest::prop_assert!(!checked.has_errors(), "{}", rendered(&checked));
        let item = &checked.evolve[0];
        let problem = Simulation::from_evolve(checked.program.clone().unwrap(), item).unwrap();
        let shape = fsac::evolve::genome::Shape::from_skills(problem.skills());
        let settings = fsac::settings::Settings { mutation_rate: 0.9, gene_rate: 0.5, ..Default::default() };
        let mut rng = fsac::rng::stream(seed, &[]);
        let mut genome = operators::random_genome(&shape, 5, &settings, &mut rng);
        for _ in 0..mutations {
            operators::mutate(&mut genome, &shape, &settings, &mut rng);
        }
        let fsa = genome.to_fsa("EveryKind", &shape, problem.exits());
        let sigs = checked.table.signatures();
        for s in &fsa.states {
            let sig = &sigs[s.skill.0 as usize];
            let mut at = 0;
            for (_, kind) in &sig.params {
                for v in &s.values[at..at + kind.n_genes()] {
                    proptest::prop_assert!(kind.admits(*v), "{v} for {kind:?}");
                }
                at += kind.n_genes();
            }
        }
        let body = fsac::syntax::print(&to_syntax(&fsa, &sigs, &EmitOptions::default()));
        let text = format!("{EVERY_KIND}\n{body}");
        let again = fsac::check::check("kinds.fsa", &text, &examples_loader());
        proptest::prop_assert!(!again.has_errors(), "{text}\n{}", rendered(&again));
        let back = &again.fsas.last().unwrap().fsa;
        let bits = |f: &Fsa| -> Vec<Vec<u64>> {
            f.states.iter().map(|s| s.values.iter().map(|v| v.to_bits()).collect()).collect()
        };
        proptest::prop_assert_eq!(bits(back), bits(&fsa));
        let score = |f: &Fsa| {
            let e = run_trials(&problem, &problem.prepare(f), 20, |t| fsac::rng::stream(9, &[t]));
            (e.successes, e.faults, e.mean_reward.to_bits(), e.mean_transitions.to_bits())
        };
        proptest::prop_assert_eq!(score(back), score(&fsa));
        // Seeding a genome from the file gives the same automaton again.
        let seeded = fsac::evolve::Genome::from_fsa(back, &shape).unwrap();
        proptest::prop_assert_eq!(bits(&seeded.to_fsa("EveryKind", &shape, problem.exits())), bits(&fsa));
    }
}

/// Discrete genes: a mutated int or bool gene always moves to another value,
/// and stays at the centre of its bin.
#[test]
fn discrete_gene_mutation_takes_another_value() {
    use fsac::evolve::operators::mutate_genes;
    use fsac::settings::GeneMutation;
    let levels = [9u64, 2, 0];
    for seed in 0..200 {
        let mut r = fsac::rng::stream(seed, &[]);
        let start = [
            fsac::fsa::param::centre(4, 9),
            fsac::fsa::param::centre(1, 2),
            0.5,
        ];
        let mut genes = start;
        mutate_genes(
            &mut genes,
            &levels,
            1.0,
            0.05,
            GeneMutation::Independent,
            &mut r,
        );
        for (i, &n) in levels.iter().enumerate().take(2) {
            let k = fsac::fsa::param::bin(genes[i], n);
            assert_ne!(genes[i], start[i], "gene {i} did not move");
            assert_eq!(genes[i], fsac::fsa::param::centre(k, n));
        }
    }
}

/// `fsac check --table` shows the new kinds, in text and in JSON.
#[test]
fn the_table_shows_every_kind() {
    let file = "tests/data/check/ok_param_kinds.fsa";
    let text = stdout(&fsac_bin(&["check", "--table", file], &root()));
    assert!(
        text.contains("count: int in -2..6 (1 genes)") && text.contains("flag: bool (1 genes)"),
        "{text}"
    );
    let out = fsac_bin(&["check", "--table", "--format", "json", file], &root());
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json");
    let params = &json["skills"][0]["params"];
    assert_eq!(params[2]["kind"]["Int"]["hi"], 6, "{params}");
    assert_eq!(params[3]["kind"], "Bool", "{params}");
}

/// A choice parameter in the table: its enum and variants, in text and JSON.
#[test]
fn the_table_shows_a_choice() {
    let file = "tests/data/check/ok_enum_choice_param.fsa";
    let text = stdout(&fsac_bin(&["check", "--table", file], &root()));
    assert!(
        text.contains("side: one of Side {left, right, straight} (1 genes)"),
        "{text}"
    );
    let out = fsac_bin(&["check", "--table", "--format", "json", file], &root());
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("json");
    let side = &json["skills"][0]["params"][0];
    assert_eq!(side["ty"], "one of Side {left, right, straight}", "{side}");
    assert_eq!(
        side["kind"]["Choice"]["variants"],
        serde_json::json!(["left", "right", "straight"]),
        "{side}"
    );
}
