//! The settings of a search: every key an `evolve` item may set, its type, default and source.
//!
//! The checker validates `evolve` items against [`SETTINGS`] (so a key added
//! here is accepted everywhere at once); the CLI applies command-line
//! overrides through [`Settings::set`].

use serde::{Deserialize, Serialize};

/// The kind of value a setting takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SettingKind {
    /// A whole number with inclusive bounds.
    Int {
        min: i64,
        max: i64,
    },
    /// A real number with inclusive bounds.
    Real {
        min: f64,
        max: f64,
    },
    Bool,
    /// One of the listed names.
    Choice(&'static [&'static str]),
}

/// A checked setting value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SettingValue {
    Int(i64),
    Real(f64),
    Bool(bool),
    Choice(String),
}

/// What the documentation and the checker know of one setting.
#[derive(Clone, Copy, Debug)]
pub struct SettingInfo {
    pub key: &'static str,
    pub kind: SettingKind,
    /// The default, as it would be written in an `evolve` item.
    pub default: &'static str,
    pub doc: &'static str,
    /// Where the default comes from (the paper, the original code, or fsac's own choice).
    pub source: &'static str,
}

/// Every numeric or named setting. `world`, `skills` and `reward` name items
/// and are handled by the checker itself.
pub const SETTINGS: &[SettingInfo] = &[
    SettingInfo {
        key: "population",
        kind: SettingKind::Int {
            min: 2,
            max: 1_000_000,
        },
        default: "200",
        doc: "individuals per generation",
        source: "original code, explore v3 (v2 ran islands of 50)",
    },
    SettingInfo {
        key: "generations",
        kind: SettingKind::Int {
            min: 0,
            max: 1_000_000_000,
        },
        default: "400",
        doc: "generations to run",
        source: "paper: the explorer appeared after about 400 generations",
    },
    SettingInfo {
        key: "trials",
        kind: SettingKind::Int {
            min: 1,
            max: 1_000_000,
        },
        default: "300",
        doc: "trials (random worlds) per evaluation",
        source: "paper",
    },
    SettingInfo {
        key: "max_transitions",
        kind: SettingKind::Int {
            min: 1,
            max: 1_000_000,
        },
        default: "30",
        doc: "skill executions allowed in one trial before it ends with `timeout`",
        source: "original code, explore v2",
    },
    SettingInfo {
        key: "seed",
        kind: SettingKind::Int {
            min: 0,
            max: i64::MAX,
        },
        default: "1",
        doc: "the run seed; every random draw derives from it",
        source: "fsac",
    },
    SettingInfo {
        key: "initial_states",
        kind: SettingKind::Int {
            min: 1,
            max: 100_000,
        },
        default: "100",
        doc: "states of each automaton of the first generation, before pruning",
        source: "original code (explore)",
    },
    SettingInfo {
        key: "selection",
        kind: SettingKind::Choice(&["roulette", "tournament"]),
        default: "roulette",
        doc: "parent selection: roulette wheel on linearly scaled fitness, or tournament",
        source: "original code",
    },
    SettingInfo {
        key: "tournament_size",
        kind: SettingKind::Int { min: 1, max: 1000 },
        default: "3",
        doc: "individuals per tournament (with `selection: tournament`)",
        source: "fsac",
    },
    SettingInfo {
        key: "elitism",
        kind: SettingKind::Int {
            min: 0,
            max: 1_000_000,
        },
        default: "1",
        doc: "best individuals copied unchanged into the next generation",
        source: "original code, explore v2",
    },
    SettingInfo {
        key: "crossover_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.1",
        doc: "probability that a pair of parents is crossed over",
        source: "original code",
    },
    SettingInfo {
        key: "mutation_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.1",
        doc: "per-state mutation probability (also the per-gene and start-change rate)",
        source: "original code",
    },
    SettingInfo {
        key: "add_state_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.01",
        doc: "probability per child of adding a state",
        source: "original code (effective value)",
    },
    SettingInfo {
        key: "remove_state_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.01",
        doc: "probability per child of removing a state",
        source: "original code",
    },
    SettingInfo {
        key: "gene_sigma",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.05",
        doc: "standard deviation of the Gaussian gene mutation (genes are clamped to [0, 1])",
        source: "original code",
    },
    SettingInfo {
        key: "big_change_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.1",
        doc: "probability that a mutated state gets a new skill, fresh genes and fresh transitions",
        source: "original code (the original used mutation_rate here)",
    },
    SettingInfo {
        key: "reroute_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "1",
        doc: "probability that a mutated state without a big change re-routes one transition",
        source: "original code (always re-routed)",
    },
    SettingInfo {
        key: "gene_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.1",
        doc: "per-gene mutation rate of a mutated state (see gene_mutation)",
        source: "original code (the original used mutation_rate here)",
    },
    SettingInfo {
        key: "start_change_rate",
        kind: SettingKind::Real { min: 0.0, max: 1.0 },
        default: "0.1",
        doc: "probability per child of choosing a new start state",
        source: "original code (the original used mutation_rate here)",
    },
    SettingInfo {
        key: "gene_mutation",
        kind: SettingKind::Choice(&["pyevolve", "independent"]),
        default: "pyevolve",
        doc: "`pyevolve`: if gene_rate × genes < 1 each gene mutates with gene_rate, else exactly \
              round(gene_rate × genes) genes drawn with replacement; `independent`: each gene \
              mutates with gene_rate",
        source: "original code (Pyevolve G1DListMutatorRealGaussian)",
    },
    SettingInfo {
        key: "prune",
        kind: SettingKind::Choice(&["always", "original"]),
        default: "always",
        doc: "`always` removes every state unreachable from the start; `original` keeps them \
              when at most 2 states are reachable",
        source: "fsac (the paper says every unreachable state is removed)",
    },
    SettingInfo {
        key: "crossover_pairing",
        kind: SettingKind::Choice(&["bfs", "number"]),
        default: "bfs",
        doc: "how the states of the two exchanged neighbourhoods are paired: in breadth-first \
              order, or by ascending state number (close to the original's set order)",
        source: "fsac",
    },
    SettingInfo {
        key: "max_states",
        kind: SettingKind::Int {
            min: 0,
            max: 1_000_000,
        },
        default: "0",
        doc: "adding a state is skipped when an automaton already has this many (0: no bound)",
        source: "fsac",
    },
    SettingInfo {
        key: "common_random_numbers",
        kind: SettingKind::Bool,
        default: "true",
        doc: "score every individual of a generation on the same trial streams (else each \
              individual gets its own worlds, as in the original)",
        source: "fsac",
    },
    SettingInfo {
        key: "elitism_mode",
        kind: SettingKind::Choice(&["copy", "original"]),
        default: "copy",
        doc: "`copy`: the elites take the first places of the next generation; `original`: the \
              whole generation is bred, then the re-scored best of the previous one replaces \
              the worst if it beats the new best (Pyevolve fork)",
        source: "fsac; original code for `original`",
    },
    SettingInfo {
        key: "elite_reevaluate",
        kind: SettingKind::Bool,
        default: "true",
        doc: "score elites again on the new generation's trials (else they keep their old score)",
        source: "original code (the authors' Pyevolve fork re-evaluates the elite)",
    },
    SettingInfo {
        key: "islands",
        kind: SettingKind::Int {
            min: 1,
            max: 10_000,
        },
        default: "1",
        doc: "sub-populations that breed separately (population is split evenly; elitism and \
              selection apply per island)",
        source: "original code (MPI islands, one per process; their number is not recorded)",
    },
    SettingInfo {
        key: "migration_interval",
        kind: SettingKind::Int {
            min: 1,
            max: 1_000_000,
        },
        default: "1",
        doc: "generations between migrations (with islands > 1)",
        source: "original code, explore v2",
    },
    SettingInfo {
        key: "migrants",
        kind: SettingKind::Int {
            min: 0,
            max: 1_000_000,
        },
        default: "1",
        doc: "best individuals of each island that replace the worst of the next island (ring)",
        source: "original code, explore v2",
    },
    SettingInfo {
        key: "final_candidates",
        kind: SettingKind::Int {
            min: 0,
            max: 100_000,
        },
        default: "0",
        doc: "at the end, re-test this many candidates (best of the final generation and the \
              best of each of the last generations) on final_trials fresh trials and return \
              the best of them (0: return the best of the final generation)",
        source: "fsac",
    },
    SettingInfo {
        key: "final_trials",
        kind: SettingKind::Int {
            min: 1,
            max: 100_000_000,
        },
        default: "2000",
        doc: "trials per candidate of the final re-test (with final_candidates > 0)",
        source: "fsac",
    },
];

/// Looks a setting up by key.
pub fn setting_info(key: &str) -> Option<&'static SettingInfo> {
    SETTINGS.iter().find(|s| s.key == key)
}

impl SettingValue {
    /// Reads a value written as in an `evolve` item (`200`, `0.1`, `true`, `roulette`).
    pub fn parse(kind: SettingKind, text: &str) -> Result<SettingValue, String> {
        let text = text.trim();
        let value = match kind {
            SettingKind::Int { .. } => SettingValue::Int(
                text.parse()
                    .map_err(|_| format!("expected a whole number, found `{text}`"))?,
            ),
            SettingKind::Real { .. } => SettingValue::Real(
                text.parse()
                    .map_err(|_| format!("expected a number, found `{text}`"))?,
            ),
            SettingKind::Bool => match text {
                "true" => SettingValue::Bool(true),
                "false" => SettingValue::Bool(false),
                _ => return Err(format!("expected `true` or `false`, found `{text}`")),
            },
            SettingKind::Choice(_) => SettingValue::Choice(text.to_string()),
        };
        check_value(kind, &value)?;
        Ok(value)
    }
}

/// Checks a value against a kind and its bounds.
pub fn check_value(kind: SettingKind, value: &SettingValue) -> Result<(), String> {
    match (kind, value) {
        (SettingKind::Int { min, max }, SettingValue::Int(v)) => {
            if (min..=max).contains(v) {
                Ok(())
            } else {
                Err(format!("{v} is outside {min}..{max}"))
            }
        }
        (SettingKind::Real { min, max }, SettingValue::Real(v)) => {
            if v.is_finite() && *v >= min && *v <= max {
                Ok(())
            } else {
                Err(format!("{v} is outside {min}..{max}"))
            }
        }
        (SettingKind::Real { min, max }, SettingValue::Int(v)) => check_value(
            SettingKind::Real { min, max },
            &SettingValue::Real(*v as f64),
        ),
        (SettingKind::Bool, SettingValue::Bool(_)) => Ok(()),
        (SettingKind::Choice(names), SettingValue::Choice(v)) => {
            if names.contains(&v.as_str()) {
                Ok(())
            } else {
                Err(format!("`{v}` is not one of: {}", names.join(", ")))
            }
        }
        (SettingKind::Int { .. }, _) => Err("expected a whole number".into()),
        (SettingKind::Real { .. }, _) => Err("expected a number".into()),
        (SettingKind::Bool, _) => Err("expected `true` or `false`".into()),
        (SettingKind::Choice(names), _) => Err(format!("expected one of: {}", names.join(", "))),
    }
}

/// Parent selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Selection {
    Roulette,
    Tournament,
}

/// Gene mutation regime.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GeneMutation {
    Pyevolve,
    Independent,
}

/// Pruning of unreachable states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Prune {
    Always,
    Original,
}

/// Pairing of the exchanged states in crossover.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Pairing {
    Bfs,
    Number,
}

/// How elites enter the next generation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ElitismMode {
    Copy,
    Original,
}

/// All settings of a search, typed. `Default` is the table's defaults (a test checks it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub population: usize,
    pub generations: u64,
    pub trials: usize,
    pub max_transitions: u32,
    pub seed: u64,
    pub initial_states: usize,
    pub selection: Selection,
    pub tournament_size: usize,
    pub elitism: usize,
    pub crossover_rate: f64,
    pub mutation_rate: f64,
    pub add_state_rate: f64,
    pub remove_state_rate: f64,
    pub gene_sigma: f64,
    pub big_change_rate: f64,
    pub reroute_rate: f64,
    pub gene_rate: f64,
    pub start_change_rate: f64,
    pub gene_mutation: GeneMutation,
    pub prune: Prune,
    pub crossover_pairing: Pairing,
    pub max_states: usize,
    pub common_random_numbers: bool,
    pub elitism_mode: ElitismMode,
    pub elite_reevaluate: bool,
    pub islands: usize,
    pub migration_interval: u64,
    pub migrants: usize,
    pub final_candidates: usize,
    pub final_trials: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            population: 200,
            generations: 400,
            trials: 300,
            max_transitions: 30,
            seed: 1,
            initial_states: 100,
            selection: Selection::Roulette,
            tournament_size: 3,
            elitism: 1,
            crossover_rate: 0.1,
            mutation_rate: 0.1,
            add_state_rate: 0.01,
            remove_state_rate: 0.01,
            gene_sigma: 0.05,
            big_change_rate: 0.1,
            reroute_rate: 1.0,
            gene_rate: 0.1,
            start_change_rate: 0.1,
            gene_mutation: GeneMutation::Pyevolve,
            prune: Prune::Always,
            crossover_pairing: Pairing::Bfs,
            max_states: 0,
            common_random_numbers: true,
            elitism_mode: ElitismMode::Copy,
            elite_reevaluate: true,
            islands: 1,
            migration_interval: 1,
            migrants: 1,
            final_candidates: 0,
            final_trials: 2000,
        }
    }
}

fn int(v: &SettingValue) -> i64 {
    match v {
        SettingValue::Int(i) => *i,
        _ => 0,
    }
}

fn real(v: &SettingValue) -> f64 {
    match v {
        SettingValue::Real(r) => *r,
        SettingValue::Int(i) => *i as f64,
        _ => 0.0,
    }
}

fn boolean(v: &SettingValue) -> bool {
    matches!(v, SettingValue::Bool(true))
}

fn choice(v: &SettingValue) -> &str {
    match v {
        SettingValue::Choice(c) => c,
        _ => "",
    }
}

impl Settings {
    /// Sets one key from a checked or unchecked value (command-line overrides).
    /// Unknown keys and values of the wrong kind or out of bounds are errors.
    pub fn set(&mut self, key: &str, value: &SettingValue) -> Result<(), String> {
        let info = setting_info(key).ok_or_else(|| format!("unknown setting `{key}`"))?;
        check_value(info.kind, value).map_err(|e| format!("setting `{key}`: {e}"))?;
        // Bounds were checked above, so the numeric conversions below cannot wrap.
        let v = value;
        match key {
            "population" => self.population = int(v) as usize,
            "generations" => self.generations = int(v) as u64,
            "trials" => self.trials = int(v) as usize,
            "max_transitions" => self.max_transitions = int(v) as u32,
            "seed" => self.seed = int(v) as u64,
            "initial_states" => self.initial_states = int(v) as usize,
            "selection" => {
                self.selection = match choice(v) {
                    "tournament" => Selection::Tournament,
                    _ => Selection::Roulette,
                }
            }
            "tournament_size" => self.tournament_size = int(v) as usize,
            "elitism" => self.elitism = int(v) as usize,
            "crossover_rate" => self.crossover_rate = real(v),
            "mutation_rate" => self.mutation_rate = real(v),
            "add_state_rate" => self.add_state_rate = real(v),
            "remove_state_rate" => self.remove_state_rate = real(v),
            "gene_sigma" => self.gene_sigma = real(v),
            "big_change_rate" => self.big_change_rate = real(v),
            "reroute_rate" => self.reroute_rate = real(v),
            "gene_rate" => self.gene_rate = real(v),
            "start_change_rate" => self.start_change_rate = real(v),
            "gene_mutation" => {
                self.gene_mutation = match choice(v) {
                    "independent" => GeneMutation::Independent,
                    _ => GeneMutation::Pyevolve,
                }
            }
            "prune" => {
                self.prune = match choice(v) {
                    "original" => Prune::Original,
                    _ => Prune::Always,
                }
            }
            "crossover_pairing" => {
                self.crossover_pairing = match choice(v) {
                    "number" => Pairing::Number,
                    _ => Pairing::Bfs,
                }
            }
            "max_states" => self.max_states = int(v) as usize,
            "common_random_numbers" => self.common_random_numbers = boolean(v),
            "elitism_mode" => {
                self.elitism_mode = match choice(v) {
                    "original" => ElitismMode::Original,
                    _ => ElitismMode::Copy,
                }
            }
            "elite_reevaluate" => self.elite_reevaluate = boolean(v),
            "islands" => self.islands = int(v) as usize,
            "migration_interval" => self.migration_interval = int(v) as u64,
            "migrants" => self.migrants = int(v) as usize,
            "final_candidates" => self.final_candidates = int(v) as usize,
            "final_trials" => self.final_trials = int(v) as usize,
            _ => return Err(format!("setting `{key}` is not handled by the search")),
        }
        Ok(())
    }

    /// Parses `text` for `key` and sets it (`--set trials=500` on the command line).
    pub fn set_text(&mut self, key: &str, text: &str) -> Result<(), String> {
        let info = setting_info(key).ok_or_else(|| format!("unknown setting `{key}`"))?;
        let value =
            SettingValue::parse(info.kind, text).map_err(|e| format!("setting `{key}`: {e}"))?;
        self.set(key, &value)
    }

    /// The current value of a key, as the table would write it.
    pub fn get(&self, key: &str) -> Option<SettingValue> {
        let choice = |s: &str| Some(SettingValue::Choice(s.to_string()));
        match key {
            "population" => Some(SettingValue::Int(self.population as i64)),
            "generations" => Some(SettingValue::Int(self.generations as i64)),
            "trials" => Some(SettingValue::Int(self.trials as i64)),
            "max_transitions" => Some(SettingValue::Int(self.max_transitions.into())),
            "seed" => Some(SettingValue::Int(self.seed as i64)),
            "initial_states" => Some(SettingValue::Int(self.initial_states as i64)),
            "selection" => choice(match self.selection {
                Selection::Roulette => "roulette",
                Selection::Tournament => "tournament",
            }),
            "tournament_size" => Some(SettingValue::Int(self.tournament_size as i64)),
            "elitism" => Some(SettingValue::Int(self.elitism as i64)),
            "crossover_rate" => Some(SettingValue::Real(self.crossover_rate)),
            "mutation_rate" => Some(SettingValue::Real(self.mutation_rate)),
            "add_state_rate" => Some(SettingValue::Real(self.add_state_rate)),
            "remove_state_rate" => Some(SettingValue::Real(self.remove_state_rate)),
            "gene_sigma" => Some(SettingValue::Real(self.gene_sigma)),
            "big_change_rate" => Some(SettingValue::Real(self.big_change_rate)),
            "reroute_rate" => Some(SettingValue::Real(self.reroute_rate)),
            "gene_rate" => Some(SettingValue::Real(self.gene_rate)),
            "start_change_rate" => Some(SettingValue::Real(self.start_change_rate)),
            "gene_mutation" => choice(match self.gene_mutation {
                GeneMutation::Pyevolve => "pyevolve",
                GeneMutation::Independent => "independent",
            }),
            "prune" => choice(match self.prune {
                Prune::Always => "always",
                Prune::Original => "original",
            }),
            "crossover_pairing" => choice(match self.crossover_pairing {
                Pairing::Bfs => "bfs",
                Pairing::Number => "number",
            }),
            "max_states" => Some(SettingValue::Int(self.max_states as i64)),
            "common_random_numbers" => Some(SettingValue::Bool(self.common_random_numbers)),
            "elitism_mode" => choice(match self.elitism_mode {
                ElitismMode::Copy => "copy",
                ElitismMode::Original => "original",
            }),
            "elite_reevaluate" => Some(SettingValue::Bool(self.elite_reevaluate)),
            "islands" => Some(SettingValue::Int(self.islands as i64)),
            "migration_interval" => Some(SettingValue::Int(self.migration_interval as i64)),
            "migrants" => Some(SettingValue::Int(self.migrants as i64)),
            "final_candidates" => Some(SettingValue::Int(self.final_candidates as i64)),
            "final_trials" => Some(SettingValue::Int(self.final_trials as i64)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_match_the_table_and_every_key_is_handled() {
        let defaults = Settings::default();
        for info in SETTINGS {
            let parsed = SettingValue::parse(info.kind, info.default)
                .unwrap_or_else(|e| panic!("default of {}: {e}", info.key));
            let got = defaults.get(info.key).expect(info.key);
            let same = match (&parsed, &got) {
                (SettingValue::Int(a), SettingValue::Real(b)) => (*a as f64) == *b,
                _ => parsed == got,
            };
            assert!(same, "{}: table {parsed:?}, Settings {got:?}", info.key);
            let mut s = Settings::default();
            s.set(info.key, &parsed).expect(info.key);
            assert_eq!(s, defaults, "{}", info.key);
        }
    }

    #[test]
    fn bad_values_are_errors() {
        let mut s = Settings::default();
        assert!(s.set_text("population", "1").is_err());
        assert!(s.set_text("selection", "lottery").is_err());
        assert!(s.set_text("nope", "1").is_err());
        assert!(s.set_text("crossover_rate", "1.5").is_err());
        s.set_text("selection", "tournament").unwrap();
        assert_eq!(s.selection, Selection::Tournament);
    }
}
