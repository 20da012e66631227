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
