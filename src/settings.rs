//! The settings of a search: every key an `evolve` item may set, its type,
//! bounds, default, meaning and where the default comes from, each declared
//! once in the `settings!` invocation below.
//!
//! A leaf module (it uses nothing of the crate), so that everything that
//! knows the settings reads this one table: the checker validates `evolve`
//! items against [`SETTINGS`], the search reads the typed [`Settings`], the
//! CLI applies `--set` through [`Settings::set_text`] and prints [`text`],
//! and docs/settings.md is [`markdown`].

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

/// A field type of [`Settings`]: how a checked [`SettingValue`] becomes one and back.
trait Field: Sized {
    /// `None` only for a value [`check_value`] rejects for the field's kind.
    fn from_value(v: &SettingValue) -> Option<Self>;
    fn to_value(&self) -> SettingValue;
}

macro_rules! int_fields {
    ($($t:ty),*) => {$(
        impl Field for $t {
            fn from_value(v: &SettingValue) -> Option<Self> {
                match v {
                    SettingValue::Int(i) => <$t>::try_from(*i).ok(),
                    _ => None,
                }
            }
            fn to_value(&self) -> SettingValue {
                SettingValue::Int(i64::try_from(*self).unwrap_or(i64::MAX))
            }
        }
    )*};
}

int_fields!(u32, u64, usize);

impl Field for f64 {
    fn from_value(v: &SettingValue) -> Option<Self> {
        match v {
            SettingValue::Real(r) => Some(*r),
            // `reroute_rate: 1` is a real written without a point.
            SettingValue::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
    fn to_value(&self) -> SettingValue {
        SettingValue::Real(*self)
    }
}

impl Field for bool {
    fn from_value(v: &SettingValue) -> Option<Self> {
        match v {
            SettingValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
    fn to_value(&self) -> SettingValue {
        SettingValue::Bool(*self)
    }
}

/// Declares the enum of a choice setting with the name of each variant, once:
/// the serde spelling (checkpoints), the table's `SettingKind::Choice`,
/// parsing and [`Settings::get`] all use these names.
macro_rules! choice {
    ($(#[$doc:meta])* $name:ident { $($variant:ident = $text:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
        pub enum $name {
            $(#[serde(rename = $text)] $variant,)+
        }

        impl $name {
            /// Every name, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($text),+];

            pub const fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text,)+
                }
            }

            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $($text => Some($name::$variant),)+
                    _ => None,
                }
            }
        }

        impl Field for $name {
            fn from_value(v: &SettingValue) -> Option<Self> {
                match v {
                    SettingValue::Choice(c) => Self::from_name(c),
                    _ => None,
                }
            }
            fn to_value(&self) -> SettingValue {
                SettingValue::Choice(self.name().to_string())
            }
        }
    };
}

choice! {
    /// Parent selection.
    Selection { Roulette = "roulette", Tournament = "tournament" }
}

choice! {
    /// Gene mutation regime.
    GeneMutation { Pyevolve = "pyevolve", Independent = "independent" }
}

choice! {
    /// Pruning of unreachable states.
    Prune { Always = "always", Original = "original" }
}

choice! {
    /// Pairing of the exchanged states in crossover.
    Pairing { Bfs = "bfs", Number = "number" }
}

choice! {
    /// How elites enter the next generation.
    ElitismMode { Copy = "copy", Original = "original" }
}

/// The pieces of one setting that depend on its kind (see `settings!`).
macro_rules! setting {
    (@kind Choice, $ty:ident) => { SettingKind::Choice($ty::NAMES) };
    (@kind $kind:ident $({ $($bounds:tt)* })?, $ty:ident) => { SettingKind::$kind $({ $($bounds)* })? };
    // A real default may be written without a point (`1`), as the table shows it.
    (@value Real, $ty:ident, $d:tt) => { $d as f64 };
    (@value Choice, $ty:ident, $d:tt) => { $ty::$d };
    (@value $kind:ident, $ty:ident, $d:tt) => { $d };
    (@text Choice, $ty:ident, $d:tt) => { $ty::$d.name() };
    (@text $kind:ident, $ty:ident, $d:tt) => { stringify!($d) };
}

/// Declares every setting once, as
/// `key: FieldType = default, Kind { bounds }, "meaning", "source";`,
/// and generates from that the [`Settings`] struct, its default, the
/// [`SETTINGS`] table and [`Settings::set`] / [`Settings::get`].
macro_rules! settings {
    ($($key:ident: $ty:ident = $default:tt, $kind:ident $({ $($bounds:tt)* })?,
        $doc:literal, $source:literal;)*) => {
        /// All settings of a search, typed. Its serde form is the checkpoint's
        /// `settings`: renaming a field breaks old checkpoints.
        /// A key missing from an older checkpoint takes its default.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(default)]
        pub struct Settings {
            $(#[doc = $doc] pub $key: $ty,)*
        }

        impl Settings {
            /// The table's defaults, usable in constants.
            pub const DEFAULT: Settings = Settings {
                $($key: setting!(@value $kind, $ty, $default),)*
            };

            /// Sets one key from a checked or unchecked value (command-line overrides).
            /// Unknown keys and values of the wrong kind or out of bounds are errors.
            pub fn set(&mut self, key: &str, value: &SettingValue) -> Result<(), String> {
                let info = setting_info(key).ok_or_else(|| format!("unknown setting `{key}`"))?;
                check_value(info.kind, value).map_err(|e| format!("setting `{key}`: {e}"))?;
                let fitted = match key {
                    $(stringify!($key) => Field::from_value(value).map(|v| self.$key = v),)*
                    _ => None,
                };
                fitted.ok_or_else(|| format!("setting `{key}`: {value:?} does not fit the field"))
            }

            /// The current value of a key, as the table would write it.
            pub fn get(&self, key: &str) -> Option<SettingValue> {
                match key {
                    $(stringify!($key) => Some(self.$key.to_value()),)*
                    _ => None,
                }
            }
        }

        /// Every numeric or named setting, in declaration order. `world`,
        /// `skills` and `reward` name items and are handled by the checker itself.
        pub const SETTINGS: &[SettingInfo] = &[$(SettingInfo {
            key: stringify!($key),
            kind: setting!(@kind $kind $({ $($bounds)* })?, $ty),
            default: setting!(@text $kind, $ty, $default),
            doc: $doc,
            source: $source,
        },)*];
    };
}

settings! {
    population: usize = 200, Int { min: 2, max: 1_000_000 },
        "individuals per generation",
        "original code, explore v3 (v2 ran islands of 50)";
    generations: u64 = 400, Int { min: 0, max: 1_000_000_000 },
        "generations to run",
        "paper: the explorer appeared after about 400 generations";
    trials: usize = 300, Int { min: 1, max: 1_000_000 },
        "trials (random worlds) per evaluation",
        "paper";
    max_transitions: u32 = 30, Int { min: 1, max: 1_000_000 },
        "skill executions allowed in one trial before it ends with `timeout`",
        "original code, explore v2";
    seed: u64 = 1, Int { min: 0, max: i64::MAX },
        "the run seed; every random draw derives from it",
        "fsac";
    initial_states: usize = 100, Int { min: 1, max: 100_000 },
        "states of each automaton of the first generation, before pruning",
        "original code (explore)";
    selection: Selection = Roulette, Choice,
        "parent selection: roulette wheel on linearly scaled fitness, or tournament",
        "original code";
    tournament_size: usize = 3, Int { min: 1, max: 1000 },
        "individuals per tournament (with `selection: tournament`)",
        "fsac";
    elitism: usize = 1, Int { min: 0, max: 1_000_000 },
        "best individuals copied unchanged into the next generation",
        "original code, explore v2";
    crossover_rate: f64 = 0.1, Real { min: 0.0, max: 1.0 },
        "probability that a pair of parents is crossed over",
        "original code";
    mutation_rate: f64 = 0.1, Real { min: 0.0, max: 1.0 },
        "per-state mutation probability (also the per-gene and start-change rate)",
        "original code";
    add_state_rate: f64 = 0.01, Real { min: 0.0, max: 1.0 },
        "probability per child of adding a state",
        "original code (effective value)";
    remove_state_rate: f64 = 0.01, Real { min: 0.0, max: 1.0 },
        "probability per child of removing a state",
        "original code";
    gene_sigma: f64 = 0.05, Real { min: 0.0, max: 1.0 },
        "standard deviation of the Gaussian gene mutation (genes are clamped to [0, 1])",
        "original code";
    big_change_rate: f64 = 0.1, Real { min: 0.0, max: 1.0 },
        "probability that a mutated state gets a new skill, fresh genes and fresh transitions",
        "original code (the original used mutation_rate here)";
    reroute_rate: f64 = 1, Real { min: 0.0, max: 1.0 },
        "probability that a mutated state without a big change re-routes one transition",
        "original code (always re-routed)";
    gene_rate: f64 = 0.1, Real { min: 0.0, max: 1.0 },
        "per-gene mutation rate of a mutated state (see gene_mutation)",
        "original code (the original used mutation_rate here)";
    start_change_rate: f64 = 0.1, Real { min: 0.0, max: 1.0 },
        "probability per child of choosing a new start state",
        "original code (the original used mutation_rate here)";
    gene_mutation: GeneMutation = Pyevolve, Choice,
        "`pyevolve`: if gene_rate × genes < 1 each gene mutates with gene_rate, else exactly \
         round(gene_rate × genes) genes drawn with replacement; `independent`: each gene \
         mutates with gene_rate",
        "original code (Pyevolve G1DListMutatorRealGaussian)";
    prune: Prune = Always, Choice,
        "`always` removes every state unreachable from the start; `original` keeps them \
         when at most 2 states are reachable",
        "fsac (the paper says every unreachable state is removed)";
    crossover_pairing: Pairing = Bfs, Choice,
        "how the states of the two exchanged neighbourhoods are paired: in breadth-first \
         order, or by ascending state number (close to the original's set order)",
        "fsac";
    max_states: usize = 0, Int { min: 0, max: 1_000_000 },
        "adding a state is skipped when an automaton already has this many (0: no bound)",
        "fsac";
    common_random_numbers: bool = true, Bool,
        "score every individual of a generation on the same trial streams (else each \
         individual gets its own worlds, as in the original)",
        "fsac";
    elitism_mode: ElitismMode = Copy, Choice,
        "`copy`: the elites take the first places of the next generation; `original`: the \
         whole generation is bred, then the re-scored best of the previous one replaces \
         the worst if it beats the new best (Pyevolve fork)",
        "fsac; original code for `original`";
    elite_reevaluate: bool = true, Bool,
        "score elites again on the new generation's trials (else they keep their old score)",
        "original code (the authors' Pyevolve fork re-evaluates the elite)";
    islands: usize = 1, Int { min: 1, max: 10_000 },
        "sub-populations that breed separately (population is split evenly; elitism and \
         selection apply per island; `fsac evolve --islands` under `mpirun -n K` runs one \
         per rank, docs/scale.md)",
        "original code (MPI islands, one per process; their number is not recorded)";
    migration_interval: u64 = 1, Int { min: 1, max: 1_000_000 },
        "generations between migrations (with islands > 1)",
        "original code, explore v2";
    migrants: usize = 1, Int { min: 0, max: 1_000_000 },
        "best individuals of each island that replace the worst of the next island (ring)",
        "original code, explore v2";
    final_candidates: usize = 0, Int { min: 0, max: 100_000 },
        "at the end, re-test this many candidates (best of the final generation and the \
         best of each of the last generations) on final_trials fresh trials and return \
         the best of them (0: return the best of the final generation)",
        "fsac";
    final_trials: usize = 2000, Int { min: 1, max: 100_000_000 },
        "trials per candidate of the final re-test (with final_candidates > 0)",
        "fsac";
    runs: usize = 1, Int { min: 1, max: 1_000 },
        "independent runs of the search (a portfolio): run k is the run of its own seed \
         (run 0 the seed itself), each of `population` individuals; they step together, \
         and the answer is the best of their answers on common validation worlds (ties \
         to the lower run); `--target` stops at the first run whose answer passes",
        "fsac (docs/search.md, \"A portfolio of runs\")";
    target: f64 = 0, Real { min: 0.0, max: 1.0 },
        "stop at the first re-test (every 5 generations, on 5,000 held-out worlds that \
         `fsac eval` does not test on) whose answer succeeds at this rate, e.g. 0.94; \
         with runs > 1, at the first run whose answer does (0: no target, run every \
         generation; `fsac evolve --target` overrides it)",
        "fsac (docs/search.md, \"A portfolio of runs\")";
    halving_every: u64 = 0, Int { min: 0, max: 1_000_000 },
        "with runs > 1: every this many generations, drop the weaker half of the runs \
         still going, by their answers on the validation worlds (successive halving; \
         0: never)",
        "fsac (docs/search.md)";
    age_layers: usize = 0, Int { min: 0, max: 100 },
        "age layers of each island (ALPS, Hornby 2006; 0 or 1: off): the island is split \
         into this many equal layers; layer i admits automata whose random ancestor is \
         younger than age_gap × 1, 2, 4, 9, 16, … generations (the top layer: any age), \
         parents come from a layer and the one below, an automaton too old for its layer \
         moves up if it beats the worst there, and every age_gap generations the bottom \
         layer is drawn afresh (with elitism_mode `copy`)",
        "Hornby 2006 (docs/search.md, \"ALPS\")";
    age_gap: u64 = 10, Int { min: 1, max: 1_000_000 },
        "generations between fresh draws of the bottom age layer (with age_layers > 1)",
        "Hornby 2006 (docs/search.md, \"ALPS\")";
    map_elites: usize = 0, Int { min: 0, max: 1_000_000 },
        "MAP-Elites archive of each island (Mouret & Clune 2015; 0: off): each generation \
         keeps the best automaton of each cell, at most this many (the best cells, and at \
         most half the island) in place of `elitism`'s elites, and breeds the rest of the \
         island from them; a \
         cell is, per skill, the octave of its count of reachable states (none, 1, 2–3, \
         4–7, …, up to cell_states); needs elitism_mode `copy`; tournament_size 1 selects \
         parents uniformly, as MAP-Elites does",
        "Mouret & Clune 2015 (docs/search.md, \"MAP-Elites\")";
    cell_states: usize = 6, Int { min: 0, max: 32 },
        "with map_elites: the octave of a skill's state count (1: one state, 2: 2–3, 3: 4–7, …) \
         from which a cell stops telling counts apart (0: no cells, the archive is the \
         island's map_elites best automata: truncation selection, for comparison)",
        "fsac (docs/search.md, \"MAP-Elites\")";
}

impl Default for Settings {
    fn default() -> Self {
        Settings::DEFAULT
    }
}

/// Looks a setting up by key.
pub fn setting_info(key: &str) -> Option<&'static SettingInfo> {
    SETTINGS.iter().find(|s| s.key == key)
}

impl Settings {
    /// Checks every value against the table's bounds, as the checker holds an
    /// `evolve` item to them: for settings that did not come through it (a
    /// checkpoint, which anyone may have edited; `--generations`).
    pub fn check_bounds(&self) -> Result<(), String> {
        for info in SETTINGS {
            if let Some(value) = self.get(info.key) {
                check_value(info.kind, &value).map_err(|e| format!("`{}`: {e}", info.key))?;
            }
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
}

impl SettingKind {
    /// The values a setting takes, for people: `whole number in 2..1000000`,
    /// `roulette or tournament`; `quote` wraps names and numbers (`` ` `` in markdown).
    pub fn describe(&self, quote: &str) -> String {
        let q = |s: &dyn std::fmt::Display| format!("{quote}{s}{quote}");
        match *self {
            SettingKind::Int { min, max: i64::MAX } => format!("whole number ≥ {}", q(&min)),
            SettingKind::Int { min, max } => {
                format!("whole number in {}", q(&format!("{min}..{max}")))
            }
            SettingKind::Real { min, max } => format!("number in {}", q(&format!("{min}..{max}"))),
            SettingKind::Bool => format!("{} or {}", q(&"true"), q(&"false")),
            SettingKind::Choice(names) => {
                let names: Vec<String> = names.iter().map(|n| q(n)).collect();
                names.join(" or ")
            }
        }
    }
}

/// The settings as an aligned text table (`fsac evolve --list-settings`).
pub fn text() -> String {
    let header = ["key", "values", "default", "meaning"];
    let rows: Vec<[String; 4]> = SETTINGS
        .iter()
        .map(|s| {
            let kind = s.kind.describe("");
            [s.key.into(), kind, s.default.into(), s.doc.into()]
        })
        .collect();
    let mut widths = header.map(str::len);
    for row in &rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    for row in std::iter::once(header.map(String::from)).chain(rows) {
        let mut line = String::new();
        for (k, (cell, w)) in row.iter().zip(widths).enumerate() {
            if k + 1 == row.len() {
                line.push_str(cell);
            } else {
                let pad = w - cell.chars().count();
                line.push_str(&format!("{cell}{}  ", " ".repeat(pad)));
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out.push_str("\nWhere each default comes from: docs/settings.md (`--format markdown`).\n");
    out
}

/// The page docs/settings.md: how to set the settings, and the table
/// (a test keeps the committed page equal to this).
pub fn markdown() -> String {
    let mut out = String::from(MARKDOWN_INTRO);
    out.push_str("| key | values | default | meaning | default from |\n");
    out.push_str("|---|---|---|---|---|\n");
    let cell = |s: &str| s.replace('|', "\\|");
    for s in SETTINGS {
        out.push_str(&format!(
            "| `{}` | {} | `{}` | {} | {} |\n",
            s.key,
            cell(&s.kind.describe("`")),
            s.default,
            cell(s.doc),
            cell(s.source)
        ));
    }
    out
}

const MARKDOWN_INTRO: &str = "\
<!-- Generated from src/settings.rs; do not edit. Regenerate with: \
cargo run -q -- evolve --list-settings --format markdown > docs/settings.md -->

# `evolve` settings

Every key an `evolve` item may set besides `world`, `skills`, `reward` and
`success` (the exits that count as success: docs/language.md), one per
line; a key not written takes its default:

```fsa
evolve Explorer {
    world: Room
    skills: NeuralNetwork, RobotMove, ExitSuccess
    reward: found
    population: 100
    selection: tournament
}
```

`fsac evolve SPEC --set KEY=VALUE` (repeatable) overrides a setting for one
run, on top of the item (`--seed N` and `--generations N` are shortcuts):
`fsac evolve examples/explore.fsa --set population=100 --set mutation_rate=0.2`.
Bounds `a..b` include both ends. `fsac evolve --list-settings` prints this
table; `fsac check` rejects an unknown key or a value out of bounds.
docs/search.md explains the choices behind the defaults.

";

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

    /// Checkpoints store `Settings` as JSON: its field names and choice
    /// spellings are a file format (this is the shape before the table was a macro).
    #[test]
    fn checkpoint_shape_is_unchanged() {
        let old = r#"{"population":200,"generations":400,"trials":300,"max_transitions":30,"seed":1,"initial_states":100,"selection":"roulette","tournament_size":3,"elitism":1,"crossover_rate":0.1,"mutation_rate":0.1,"add_state_rate":0.01,"remove_state_rate":0.01,"gene_sigma":0.05,"big_change_rate":0.1,"reroute_rate":1.0,"gene_rate":0.1,"start_change_rate":0.1,"gene_mutation":"pyevolve","prune":"always","crossover_pairing":"bfs","max_states":0,"common_random_numbers":true,"elitism_mode":"copy","elite_reevaluate":true,"islands":1,"migration_interval":1,"migrants":1,"final_candidates":0,"final_trials":2000}"#;
        // Keys added since are appended, and an old checkpoint reads with their defaults.
        let now = serde_json::to_string(&Settings::default()).unwrap();
        assert_eq!(
            now,
            format!(
                "{},\"runs\":1,\"target\":0.0,\"halving_every\":0,\"age_layers\":0,\"age_gap\":10,\"map_elites\":0,\"cell_states\":6}}",
                &old[..old.len() - 1]
            )
        );
        let mut s: Settings = serde_json::from_str(old).unwrap();
        assert_eq!(s, Settings::default());
        s.elitism_mode = ElitismMode::Original;
        s.crossover_pairing = Pairing::Number;
        let text = serde_json::to_string(&s).unwrap();
        assert!(text.contains(r#""elitism_mode":"original""#), "{text}");
        assert!(text.contains(r#""crossover_pairing":"number""#), "{text}");
    }

    #[test]
    fn every_choice_name_round_trips() {
        for info in SETTINGS {
            let SettingKind::Choice(names) = info.kind else {
                continue;
            };
            for name in names {
                let mut s = Settings::default();
                s.set_text(info.key, name).expect(name);
                assert_eq!(
                    s.get(info.key),
                    Some(SettingValue::Choice(name.to_string()))
                );
                assert_eq!(serde_json::to_value(&s).unwrap()[info.key], *name);
            }
        }
    }

    #[test]
    fn the_docs_list_every_setting() {
        let (text, page) = (text(), markdown());
        for info in SETTINGS {
            assert!(
                text.lines().any(|l| l.starts_with(info.key)),
                "{}",
                info.key
            );
            assert!(
                page.contains(&format!("| `{}` |", info.key)),
                "{}",
                info.key
            );
        }
    }
}
