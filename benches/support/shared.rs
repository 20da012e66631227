//! What the benchmarks share: the generated big spec, a loader serving the
//! example modules it imports from memory, a loader reading `examples/`,
//! `explore.fsa`'s search problem, medians and alternated pairs.

use fsac::source::Loader;
use std::path::Path;
use std::time::{Duration, Instant};

/// Serves the stdlib-free example modules from memory.
pub struct MapLoader(pub Vec<(String, String)>);

impl MapLoader {
    /// The modules the big spec needs, read with `read` (a path under `examples/`).
    pub fn examples(read: impl Fn(&str) -> String) -> MapLoader {
        MapLoader(vec![
            ("pr2/skills.fsa".into(), read("pr2/skills.fsa")),
            ("pr2/world.fsa".into(), read("pr2/world.fsa")),
            ("world.fsa".into(), read("pr2/world.fsa")),
        ])
    }
}

impl Loader for MapLoader {
    fn load(&self, _relative_to: &str, path: &str) -> Result<(String, String), String> {
        self.0
            .iter()
            .find(|(n, _)| n == path)
            .map(|(n, t)| (n.clone(), t.clone()))
            .ok_or_else(|| format!("no {path}"))
    }
}

/// Reads files below `examples/`.
pub struct Examples;

impl Loader for Examples {
    fn load(&self, relative_to: &str, path: &str) -> Result<(String, String), String> {
        let dir = Path::new(relative_to).parent().unwrap_or(Path::new(""));
        let name = dir.join(path).to_string_lossy().replace('\\', "/");
        let full = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("examples")
            .join(&name);
        std::fs::read_to_string(full)
            .map(|t| (name, t))
            .map_err(|e| e.to_string())
    }
}

/// A spec of one automaton of `n_states` states over the exploration skills
/// (3,000 states: 20,007 lines), with comments.
pub fn spec(n_states: usize) -> String {
    let mut out = String::from("// Generated for the front-end benchmark.\nuse pr2.skills.{NeuralNetwork, RobotMove, ExitSuccess}\n\n");
    out.push_str("fsa Big -> success {\n    start NeuralNetwork_0\n    limit 30\n\n");
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % 10_000) as f64 / 10_000.0
    };
    for i in 0..n_states {
        let target = |k: usize| (i * 7 + k * 13 + 1) % n_states;
        let name = |j: usize| match j % 3 {
            0 => format!("NeuralNetwork_{j}"),
            1 => format!("RobotMove_{j}"),
            _ => format!("ExitSuccess_{j}"),
        };
        match i % 3 {
            0 => {
                let genes: Vec<String> = (0..21).map(|_| format!("{:.4}", next())).collect();
                out.push_str(&format!(
                    "    state {} = NeuralNetwork(\n        brain: [\n            {},\n            {},\n            {},\n        ],\n    ) {{\n        success -> {}\n    }}\n\n",
                    name(i),
                    genes[..10].join(", "),
                    genes[10..20].join(", "),
                    genes[20],
                    name(target(0))
                ));
            }
            1 => out.push_str(&format!(
                "    // moves where the last network points\n    state {} = RobotMove {{\n        success -> {}\n        failure -> {}\n    }}\n\n",
                name(i),
                name(target(0)),
                name(target(1))
            )),
            _ => out.push_str(&format!("    state {} = ExitSuccess {{\n        failure -> {}\n    }}\n\n", name(i), name(target(0)))),
        }
    }
    out.truncate(out.trim_end().len());
    out.push_str("\n}\n");
    out
}

pub fn median(mut samples: Vec<Duration>) -> Duration {
    samples.sort();
    samples[samples.len() / 2]
}

/// The median of `runs` timed calls of `f`, after one untimed warm-up.
pub fn time(runs: usize, mut f: impl FnMut()) -> Duration {
    f();
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed()
            })
            .collect(),
    )
}

/// This process's CPU time (user + system) from `/proc/self/stat`, in clock
/// ticks of 10 ms; `None` off Linux. CPU time, unlike wall time, hardly
/// grows when other processes share the cores, so a figure from a loaded
/// machine can be compared with a target. (The tools bench uses it, the
/// front-end bench does not: hence the allow.)
#[allow(dead_code)]
pub fn cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

/// The mean CPU time of `runs` calls of `f` (after one warm-up), if known.
#[allow(dead_code)]
pub fn cpu_per_call(runs: usize, mut f: impl FnMut()) -> Option<Duration> {
    f();
    let before = cpu_time()?;
    for _ in 0..runs {
        f();
    }
    Some((cpu_time()? - before) / runs as u32)
}

/// `explore.fsa`'s search problem, its bodies run by `engine`'s code.
pub fn explore(engine: fsac::sim::Engine) -> fsac::sim::Simulation {
    let (_, text) = Examples
        .load("explore.fsa", "explore.fsa")
        .expect("examples/explore.fsa");
    let checked = fsac::check::check("explore.fsa", &text, &Examples);
    assert!(!checked.has_errors(), "examples/explore.fsa must check");
    let item = &checked.evolve[0];
    let program = checked.program.clone().expect("program");
    let exe = fsac::sim::Executable::with_engine(program, engine);
    fsac::sim::Simulation::on(
        exe,
        &item.skills,
        item.reward,
        item.settings.max_transitions,
    )
    .expect("simulation")
    .with_success(&item.success)
    .with_properties(&item.properties)
}

/// The median of numbers (rates, ratios).
pub fn median_of(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// `samples` pairs of rates, `a` and `b` back to back (alternating which
/// goes first, so that a burst of load hits a pair, not one side): the
/// medians of `a`, of `b`, and of the pairs' ratios b / a.
pub fn paired(
    samples: u64,
    mut a: impl FnMut(u64) -> f64,
    mut b: impl FnMut(u64) -> f64,
) -> (f64, f64, f64) {
    let (mut ra, mut rb, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for s in 0..samples {
        let (x, y) = if s % 2 == 0 {
            let x = a(s);
            (x, b(s))
        } else {
            let y = b(s);
            (a(s), y)
        };
        ra.push(x);
        rb.push(y);
        ratios.push(y / x);
    }
    (median_of(ra), median_of(rb), median_of(ratios))
}
