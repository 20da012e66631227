//! Research runner: evolves explorers on the native world and re-tests them on held-out worlds.
//!
//! `cargo bench --bench research -- [key=value ...] [--test N] [--test-seed S]
//! [--at g1,g2,...] [--every N] [--out FILE] [--threads N] [--eval FILE]
//! [--population-test K] [--switch G:key=value,...] [--properties]` (K: also
//! held-out test the K fittest of the population; G: change settings from
//! generation G on; `--properties`: the search keeps docs/results.md's
//! `moved_first` and `ends`, proved on every bred automaton)
//!
//! `key=value` are `evolve` settings. The held-out test uses streams
//! `stream(test_seed, [TEST, t])`, which the search never draws from. With
//! `--at`, the run's answer (`Search::finish`, so including the final
//! re-test of candidates) is also held-out tested at those generations.
//! Prints progress to stderr and one JSON line per test to stdout.

// Benchmarks read their inputs, the environment, and print their results.
#![allow(clippy::print_stdout, clippy::print_stderr, clippy::disallowed_methods)]

#[path = "native/explore.rs"]
mod explore;

#[path = "support/shared.rs"]
#[allow(dead_code)]
mod shared;

use fsac::evolve::run::{Control, Event, Target};
use fsac::evolve::{evaluate, tag, Genome, Problem, Run, RunConfig, Search};
use fsac::settings::Settings;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

struct Args {
    settings: Settings,
    overrides: Vec<String>,
    test: usize,
    test_seed: u64,
    at: Vec<u64>,
    every: u64,
    out: Option<String>,
    threads: usize,
    eval: Option<String>,
    population_test: usize,
    /// Settings changed from a generation on: (generation, key, value).
    switches: Vec<(u64, String, String)>,
    /// Enforce docs/results.md's two properties (`moved_first`, `ends`).
    properties: bool,
}

/// The properties `moved_first` (the success check runs only once the robot
/// moved) and `ends` (every trial ends with `success` or at the limit), as
/// the checker resolves them for the exploration skills (declared here in
/// the native world's order, so their ids are its ids), proved on every
/// bred automaton as `fsac evolve` proves them (`PropertyGuard::admits`).
fn guard(limit: u32) -> impl Fn(&fsac::Fsa) -> bool + Sync + 'static {
    const SPEC: &str = "world W { x: real = 0.0 }
skill NeuralNetwork -> success { success }
skill RobotMove -> success | failure { success }
skill ExitSuccess -> failure | exit success { success }
reward r = 0.0
property moved_first = RobotMove before ExitSuccess
property ends = eventually (exit success or timeout)
evolve E {
    world: W
    skills: NeuralNetwork, RobotMove, ExitSuccess
    reward: r
    satisfies: moved_first, ends
}
";
    let checked = fsac::check("properties.fsa", SPEC, &shared::MapLoader(Vec::new()));
    assert!(!checked.has_errors(), "the properties' spec checks");
    let program = checked.program.clone().expect("program");
    let native = explore::Explore::new(limit);
    for (i, sig) in native.skills().iter().enumerate() {
        let row = &checked.table.skills[i];
        assert_eq!(row.name, sig.name, "skill {i} is the native world's");
    }
    let g = fsac::check::PropertyGuard::new(&program, &checked.evolve[0].properties, limit);
    move |fsa| g.admits(fsa)
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        settings: Settings::default(),
        overrides: Vec::new(),
        test: 5000,
        test_seed: 2012,
        at: Vec::new(),
        every: 25,
        out: None,
        threads: 0,
        eval: None,
        population_test: 0,
        switches: Vec::new(),
        properties: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--bench" => {}
            "--test" => a.test = value("--test")?.parse().map_err(|_| "bad --test")?,
            "--test-seed" => {
                a.test_seed = value("--test-seed")?
                    .parse()
                    .map_err(|_| "bad --test-seed")?
            }
            "--at" => {
                a.at = value("--at")?
                    .split(',')
                    .map(|g| g.parse().map_err(|_| "bad --at"))
                    .collect::<Result<_, _>>()?
            }
            "--every" => a.every = value("--every")?.parse().map_err(|_| "bad --every")?,
            "--out" => a.out = Some(value("--out")?),
            "--threads" => a.threads = value("--threads")?.parse().map_err(|_| "bad --threads")?,
            "--eval" => a.eval = Some(value("--eval")?),
            "--switch" => {
                let v = value("--switch")?;
                let (g, kvs) = v.split_once(':').ok_or("--switch takes G:key=value,...")?;
                let g: u64 = g.parse().map_err(|_| "bad --switch generation")?;
                for kv in kvs.split(',') {
                    let (k, v) = kv.split_once('=').ok_or("--switch takes G:key=value,...")?;
                    // Refused here, not at generation G.
                    Settings::default().set_text(k, v)?;
                    if k == "population" {
                        return Err(
                            "--switch cannot change `population` (Search::settings_mut)".into()
                        );
                    }
                    a.switches.push((g, k.to_string(), v.to_string()));
                }
            }
            "--properties" => a.properties = true,
            "--population-test" => {
                a.population_test = value("--population-test")?
                    .parse()
                    .map_err(|_| "bad --population-test")?
            }
            kv => {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or(format!("unknown argument `{kv}`"))?;
                a.settings.set_text(k, v)?;
                a.overrides.push(kv.to_string());
            }
        }
    }
    Ok(a)
}

fn main() {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    if args.threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(args.threads)
            .build_global()
            .ok();
    }
    let mut problem = explore::Explore::new(args.settings.max_transitions);
    if args.properties {
        problem = problem.with_screen(guard(args.settings.max_transitions));
    }
    let test = |genome: &Genome| {
        let fsa = fsac::evolve::automaton(&problem, genome, "Explorer");
        let prepared = problem.prepare(&fsa);
        evaluate(&problem, &prepared, args.test as u64, |t| {
            fsac::rng::stream(args.test_seed, &[tag::TEST, t])
        })
    };
    if let Some(path) = &args.eval {
        let genome = explore::read_genome(path, &problem);
        let ev = test(&genome);
        println!(
            "{}",
            serde_json::json!({"eval": path, "max_transitions": args.settings.max_transitions,
                "test": ev.mean_reward, "trials": ev.trials, "mean_transitions": ev.mean_transitions,
                "states": genome.len()})
        );
        return;
    }
    let started = Instant::now();
    let mut settings = args.settings.clone();
    for (_, k, v) in args.switches.iter().filter(|(g, _, _)| *g == 0) {
        settings.set_text(k, v).expect("--switch setting");
    }
    let search = Search::new(&problem, settings).expect("settings");
    let report = |search: &Search<explore::Explore>, answer: Option<fsac::evolve::RunResult>| {
        let r = answer.or_else(|| search.finish()).expect("result");
        let ev = test(&r.best);
        // The plain best of the current generation, to measure what the re-test adds.
        let plain = search.best().map(|b| test(&b.genome).mean_reward);
        let line = serde_json::json!({
            "plain_best_test": plain,
            "overrides": args.overrides.join(" "),
            "seed": args.settings.seed,
            "generation": r.generation,
            "wall_s": (started.elapsed().as_secs_f64() * 10.0).round() / 10.0,
            "train_fitness": r.fitness,
            "validation": r.validation,
            "candidates": r.candidates,
            "test": ev.mean_reward,
            "test_trials": ev.trials,
            "mean_transitions": ev.mean_transitions,
            "states": r.best.len(),
            "evaluations": search.state().evaluations,
        });
        println!("{line}");
        if args.population_test > 0 {
            // Where the population stands on held-out worlds: does it hold
            // automata the answer's choice misses?
            let mut pop: Vec<_> = search.state().population.iter().collect();
            pop.sort_by(|a, b| b.fitness.total_cmp(&a.fitness));
            let tests: Vec<f64> = pop
                .iter()
                .take(args.population_test)
                .map(|i| (test(&i.genome).mean_reward * 10000.0).round() / 10000.0)
                .collect();
            let max = tests.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            println!(
                "{}",
                serde_json::json!({"generation": r.generation, "population_top_tests": tests, "max": max})
            );
        }
        if let Some(out) = &args.out {
            let doc = serde_json::json!({"result": line, "genome": r.best.to_data()});
            let path = format!("{out}.g{}.json", r.generation);
            std::fs::write(&path, serde_json::to_string_pretty(&doc).expect("json"))
                .expect("write genome");
        }
    };
    // The library's run loop, as `fsac evolve` runs it; this prints and
    // reports. A `target` setting stops it as `fsac evolve` stops (re-tests
    // every 5 generations on 5,000 `[RETEST, t]` worlds of seed 1).
    let config = RunConfig {
        target: (args.settings.target > 0.0).then_some(Target {
            rate: args.settings.target,
            every: 5,
            trials: 5000,
            seed: 1,
        }),
        checkpoint_every: None,
    };
    let mut run = Run::new(search, config);
    let on_event = |event: Event<'_, '_, explore::Explore>| {
        let Event::Generation(mut g) = event else {
            return Ok::<_, String>(Control::Continue);
        };
        let stats = g.stats;
        if stats.generation.is_multiple_of(args.every.max(1)) {
            eprintln!(
                "gen {:5} best {:.3} mean {:.3} states {:3} (mean {:5.1}) {:6.1}s",
                stats.generation,
                stats.best,
                stats.mean,
                stats.best_states,
                stats.mean_states,
                started.elapsed().as_secs_f64()
            );
        }
        if args.at.contains(&stats.generation) && !g.search().is_done() {
            report(g.search(), None);
        }
        let next = stats.generation + 1;
        for (_, k, v) in args.switches.iter().filter(|(g, _, _)| *g == next) {
            g.settings_mut().set_text(k, v)?;
        }
        Ok(Control::Continue)
    };
    let end = run
        .run(&AtomicBool::new(false), on_event)
        .expect("--switch setting");
    let answer = run
        .answer(|_| Ok::<_, String>(Control::Continue))
        .expect("answer")
        .expect("an answer");
    if let Some(r) = &answer.retest {
        eprintln!(
            "{} at generation {}: re-test {:.4} ({:?})",
            if r.reached {
                "target reached"
            } else {
                "target missed"
            },
            r.generation,
            r.eval.success_rate,
            end
        );
    }
    report(run.search(), Some(answer.result));
}
