//! The lockstep path (`sim::lockstep`) against the scalar one, trial by
//! trial: result (outcome, reward bits, transitions, fault with its span)
//! and the stream's position after the trial, on the shipped examples, on
//! random automata over the exploration skills and over
//! `tests/data/lockstep/mixed.fsa` (three network shapes, two settles in a
//! body, a settle in a branch, zero steps, faults), nested automata
//! included (the pre-grasp automaton runs the explorer); and the same
//! trials started from worlds drawn beforehand (`Problem::start`, the
//! search's way), against the same scalar ones.

use crate::support::{examples_loader, root, DirLoader};
use fsac::evolve::operators::random_genome;
use fsac::evolve::{Ending, Evaluation, Problem, Shape};
use fsac::fsa::{Fsa, SkillId};
use fsac::rng::Rng;
use fsac::settings::Settings;
use fsac::sim::{PreparedFsa, Simulation};
use rand::Rng as _;

/// Runs trials `0..n` (trial `t` on `stream(t)`) both ways and compares
/// them; returns how many succeeded, faulted, and were cut at the limit.
fn compare(
    sim: &Simulation,
    prepared: &PreparedFsa,
    n: u64,
    stream: impl Fn(u64) -> Rng,
    what: &str,
) -> (u64, u64, u64) {
    let mut lock: Vec<Rng> = (0..n).map(&stream).collect();
    let batched = sim.trial_results(prepared, &mut lock);
    // The search's way under common random numbers: worlds drawn first,
    // once, then the trials from them.
    let mut from: Vec<Rng> = (0..n).map(&stream).collect();
    let starts: Vec<_> = from.iter_mut().map(|r| sim.start(r)).collect();
    let shared = sim.trial_results_from(prepared, &starts, &mut from);
    let (mut ok, mut faults, mut timeouts) = (0, 0, 0);
    for t in 0..n {
        let mut rng = stream(t);
        let scalar = sim.trial_result(prepared, &mut rng);
        let b = &batched[t as usize];
        assert_eq!(&scalar, b, "{what}: trial {t} differs");
        assert_eq!(
            &scalar, &shared[t as usize],
            "{what}: trial {t} differs from its drawn world"
        );
        assert_eq!(
            rng, from[t as usize],
            "{what}: trial {t}: the stream after a drawn world"
        );
        assert_eq!(
            scalar.outcome.reward.to_bits(),
            b.outcome.reward.to_bits(),
            "{what}: trial {t}: reward bits"
        );
        assert_eq!(
            rng, lock[t as usize],
            "{what}: trial {t}: the streams moved differently"
        );
        // The next draw too, so "moved differently" cannot hide in equality.
        assert_eq!(
            rng.random::<u64>(),
            lock[t as usize].random::<u64>(),
            "{what}: trial {t}"
        );
        ok += u64::from(scalar.outcome.reward > 0.5);
        faults += u64::from(scalar.outcome.ending == Ending::Fault);
        timeouts += u64::from(scalar.outcome.ending == Ending::Timeout);
    }
    (ok, faults, timeouts)
}

fn example(file: &str, name: &str) -> (Simulation, Fsa) {
    let text = std::fs::read_to_string(root().join("examples").join(file)).unwrap();
    let checked = fsac::check::check(file, &text, &examples_loader());
    assert!(!checked.has_errors(), "{file}: {:?}", checked.diagnostics);
    let item = checked.fsas.iter().find(|f| f.fsa.name == name).unwrap();
    let all: Vec<SkillId> = (0..checked.table.skills.len() as u32)
        .map(SkillId)
        .collect();
    let program = checked.program.clone().unwrap();
    let sim = Simulation::new(program, &all, item.reward, item.limit.unwrap_or(30)).unwrap();
    (sim, item.fsa.clone())
}

/// The same held-out evaluation through `evaluate` (lockstep batches over
/// the pool) and trial by trial through the scalar path.
fn scalar_evaluation(sim: &Simulation, fsa: &Fsa, trials: u64, seed: u64) -> Evaluation {
    let prepared = sim.prepare(fsa);
    let mut tally = fsac::evolve::Tally::new(sim.endings(&prepared));
    for t in 0..trials {
        tally.add(&sim.trial(&prepared, &mut Simulation::test_stream(seed, t)));
    }
    tally.finish()
}

#[test]
fn the_shipped_automata_run_the_same_in_lockstep() {
    for (file, name, trials) in [
        ("explorer.fsa", "Explorer", 600u64),
        ("pregrasp-evolved.fsa", "PreGrasp", 200),
        ("figure2.fsa", "Figure2", 300),
        ("targets-evolved.fsa", "Tour", 200),
        ("hop-evolved.fsa", "Hopper", 200),
    ] {
        let (sim, fsa) = example(file, name);
        let prepared = sim.prepare(&fsa);
        let (ok, _, _) = compare(
            &sim,
            &prepared,
            trials,
            |t| Simulation::test_stream(5, t),
            file,
        );
        if file != "hop-evolved.fsa" {
            assert!(ok > 0, "{file}: no trial succeeded");
        }
        // And the summary `fsac eval` prints, bit for bit.
        assert_eq!(
            sim.evaluate(&fsa, trials, 9),
            scalar_evaluation(&sim, &fsa, trials, 9),
            "{file}"
        );
    }
}

fn random_automata(sim: &Simulation, count: usize, seed: u64) -> Vec<Fsa> {
    let shape = Shape::from_skills(sim.skills());
    let settings = Settings::default();
    let mut rng = fsac::rng::stream(seed, &[]);
    (0..count)
        .map(|k| {
            let states = 1 + k % 12;
            random_genome(&shape, states, &settings, &mut rng).to_fsa(
                "candidate",
                &shape,
                sim.exits(),
            )
        })
        .collect()
}

#[test]
fn random_explorers_run_the_same_in_lockstep() {
    let text = std::fs::read_to_string(root().join("examples/explore.fsa")).unwrap();
    let checked = fsac::check::check("explore.fsa", &text, &examples_loader());
    let sim = Simulation::from_evolve(checked.program.unwrap(), &checked.evolve[0]).unwrap();
    let mut timeouts = 0;
    for (k, fsa) in random_automata(&sim, 40, 11).iter().enumerate() {
        let prepared = sim.prepare(fsa);
        let (_, _, t) = compare(
            &sim,
            &prepared,
            70,
            |t| fsac::rng::stream(k as u64, &[t]),
            &format!("random explorer {k}"),
        );
        timeouts += t;
    }
    assert!(timeouts > 0, "no random explorer ran to the limit");
}

#[test]
fn mixed_networks_branches_and_faults_run_the_same_in_lockstep() {
    let dir = root().join("tests/data/lockstep");
    let text = std::fs::read_to_string(dir.join("mixed.fsa")).unwrap();
    let checked = fsac::check::check("mixed.fsa", &text, &DirLoader { root: dir });
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    let sim = Simulation::from_evolve(checked.program.unwrap(), &checked.evolve[0]).unwrap();
    let (mut ok, mut faults) = (0, 0);
    for (k, fsa) in random_automata(&sim, 60, 4).iter().enumerate() {
        let prepared = sim.prepare(fsa);
        let (o, f, _) = compare(
            &sim,
            &prepared,
            50,
            |t| fsac::rng::stream(100 + k as u64, &[t]),
            &format!("mixed automaton {k}"),
        );
        ok += o;
        faults += f;
    }
    // Both kinds of ending occur, so both were compared.
    assert!(ok > 0, "no mixed automaton succeeded");
    assert!(
        faults > 0,
        "no input left [0, 1]: the fault path went untested"
    );
}

/// One stream cannot be shared by two lanes, and odd batch sizes (1, a
/// prime, more than the lanes in flight) change nothing.
#[test]
fn batch_sizes_change_nothing() {
    let (sim, fsa) = example("explorer.fsa", "Explorer");
    let prepared = sim.prepare(&fsa);
    let stream = |t: u64| Simulation::test_stream(2, t);
    let mut all: Vec<Rng> = (0..97).map(stream).collect();
    let whole = sim.trial_results(&prepared, &mut all);
    for size in [1usize, 7, 16, 33] {
        let mut got = Vec::new();
        for chunk in (0..97u64).collect::<Vec<_>>().chunks(size) {
            let mut rngs: Vec<Rng> = chunk.iter().map(|&t| stream(t)).collect();
            got.extend(sim.trial_results(&prepared, &mut rngs));
        }
        assert_eq!(got, whole, "batches of {size}");
    }
}

/// The simulation with nothing shared between automata: every trial draws
/// its own world (what the search did before `Problem::start`).
struct Unshared<'a>(&'a Simulation);

impl Problem for Unshared<'_> {
    type Prepared = PreparedFsa;
    type Start = ();
    fn skills(&self) -> &[fsac::fsa::SkillSig] {
        self.0.skills()
    }
    fn exits(&self) -> &[String] {
        self.0.exits()
    }
    fn endings<'a>(&'a self, prepared: &'a PreparedFsa) -> &'a [String] {
        self.0.endings(prepared)
    }
    fn prepare(&self, fsa: &Fsa) -> PreparedFsa {
        self.0.prepare(fsa)
    }
    fn trial(&self, prepared: &PreparedFsa, rng: &mut Rng) -> fsac::evolve::TrialOutcome {
        self.0.trial(prepared, rng)
    }
    fn trials(
        &self,
        prepared: &PreparedFsa,
        streams: &mut [Rng],
        out: &mut Vec<fsac::evolve::TrialOutcome>,
    ) {
        self.0.trials(prepared, streams, out);
    }
    fn start(&self, _rng: &mut Rng) {}
    fn trials_from(
        &self,
        prepared: &PreparedFsa,
        _starts: &[()],
        streams: &mut [Rng],
        out: &mut Vec<fsac::evolve::TrialOutcome>,
    ) {
        self.0.trials(prepared, streams, out);
    }
}

/// Drawing each generation's worlds once (common random numbers) changes
/// no score: the same populations, fitness bits and statistics as a
/// search whose every trial draws its own world.
#[test]
fn a_search_on_shared_worlds_is_the_search_on_its_own_worlds() {
    let text = std::fs::read_to_string(root().join("examples/explore.fsa")).unwrap();
    let checked = fsac::check::check("explore.fsa", &text, &examples_loader());
    let sim = Simulation::from_evolve(checked.program.unwrap(), &checked.evolve[0]).unwrap();
    let settings = Settings {
        population: 24,
        trials: 40,
        generations: 4,
        elitism: 2,
        final_candidates: 0,
        ..checked.evolve[0].settings.clone()
    };
    assert!(settings.common_random_numbers);
    let mut shared = fsac::evolve::Search::new(&sim, settings.clone()).unwrap();
    let unshared_problem = Unshared(&sim);
    let mut own = fsac::evolve::Search::new(&unshared_problem, settings).unwrap();
    let mut improved = false;
    for _ in 0..=4 {
        let (a, b) = (shared.step(), own.step());
        assert_eq!((a.best, a.mean, a.worst), (b.best, b.mean, b.worst));
        improved |= a.best > shared.state().history[0].best;
    }
    assert_eq!(shared.state().population, own.state().population);
    assert!(improved, "the search never improved: nothing was compared");
}
