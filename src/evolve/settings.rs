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
];

/// Looks a setting up by key.
pub fn setting_info(key: &str) -> Option<&'static SettingInfo> {
    SETTINGS.iter().find(|s| s.key == key)
}
