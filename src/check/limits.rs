//! The sizes the checker accepts, each written once.
//!
//! A spec that checks must run: every value, world, frame, network, limit and
//! model is bounded here so that a run neither allocates without bound nor
//! faults on a size known before it starts. `docs/language.md` ("Limits")
//! lists them with their reasons.

/// The most `f64`s one value may take: a vector's length, a record's
/// flattened size (nested records and vectors included), a skill's genes.
/// Values are copied whole by the interpreter, so this keeps one copy at 512 KiB.
pub const MAX_VALUE_WIDTH: u32 = 65_536;

/// The most `f64`s a world (all its fields), or the locals of one function,
/// skill, reward or initialiser, may take: 16 values of the largest width,
/// 8 MiB, allocated per trial and per thread.
pub const MAX_FRAME_WIDTH: u32 = 1_048_576;

/// The most `f64`s the frames of one chain of calls may take together
/// (each function's parameters and locals, summed down the widest chain; the
/// calling skill, reward or world adds its own frame): a running chain holds
/// every frame at once, so this keeps it at 16 MiB however many functions
/// call each other. Two frames of the largest width.
pub const MAX_CALL_CHAIN_WIDTH: u64 = 2 * MAX_FRAME_WIDTH as u64;

/// The most iterations one `for` loop may run, each time it is entered: a
/// range longer than this is a run-time fault (E0610), so every trial ends.
/// An array has at most `MAX_VALUE_WIDTH` elements, so a loop over one fits.
pub const MAX_LOOP_ITERATIONS: u32 = 1_000_000;

/// The most steps one trial may take, counted across the whole trial (the
/// world's draw and redraws, every skill body, the reward): a step is one
/// iteration of a `for` loop or one call of a function, as the program is
/// checked (an inlined call takes its step too: `ir::ExprKind::Inlined`).
/// One step more is a run-time fault (E0650) at the loop or call, so a
/// trial ends in well under a second of work per million steps, however its
/// loops and calls nest. The shipped examples and the tests' specs take at
/// most 300 steps a trial (`tests/it/bounds.rs` measures them).
pub const MAX_TRIAL_STEPS: u64 = 10_000_000;

/// What one state of a first generation's automaton takes besides its genes,
/// in bytes (its node, edges, numbering and the genome around it): measured
/// as the peak resident size of `fsac evolve --generations 0` at two values
/// of `initial_states`, about 122 bytes a state without genes.
pub const STATE_BYTES: u64 = 128;

/// The most bytes the first generation of a search may take by the
/// estimate of [`generation_bytes`]: `population` automata of
/// `initial_states` states, each state with the genes of the widest skill of
/// the search. A search whose first generation would not fit in memory is
/// refused before it starts (in the `evolve` item, E0550, and on `--set`).
pub const MAX_GENERATION_BYTES: u64 = 2 << 30;

/// The estimate of a first generation's size, in bytes: `population ×
/// initial_states × (STATE_BYTES + 8 × genes)` (saturating).
pub fn generation_bytes(population: usize, initial_states: usize, genes: usize) -> u64 {
    let per_state = STATE_BYTES.saturating_add((genes as u64).saturating_mul(8));
    (population as u64)
        .saturating_mul(initial_states as u64)
        .saturating_mul(per_state)
}

/// Why a search of these sizes is refused: the estimate and its parts, or
/// `None` when it fits under `MAX_GENERATION_BYTES`.
pub fn generation_too_large(
    population: usize,
    initial_states: usize,
    genes: usize,
) -> Option<String> {
    let bytes = generation_bytes(population, initial_states, genes);
    (bytes > MAX_GENERATION_BYTES).then(|| {
        format!(
            "a first generation of {population} automata × {initial_states} states × ({STATE_BYTES} + 8 × {genes} genes) bytes takes about {} MiB, more than the {} MiB a generation may",
            bytes / (1 << 20),
            MAX_GENERATION_BYTES / (1 << 20)
        )
    })
}

/// How deep automata may run automata: the top automaton's states may run
/// automata down to this many levels below it. The trial machine (`sim::trial`)
/// and `fsac dot --expand` use this same number.
pub const MAX_NESTING: u32 = 16;

/// The most neurons (inputs, outputs and hidden together) of one `ctrnn`:
/// its genes grow with the square, and 256 neurons are at most 65,535 genes.
pub const MAX_NEURONS: u32 = 256;

/// The most genes one skill's parameters may take together (every state of
/// every automaton in a search holds them): the same bound as one value.
pub const MAX_SKILL_GENES: u32 = MAX_VALUE_WIDTH;

/// The most centres of an `rbf_classifier`: training, done on every check,
/// costs about rows × centres², and 400 centres on 2,000 rows take seconds.
pub const MAX_CENTERS: u32 = 400;

/// The most rows an `rbf_classifier` trains on, for the same reason.
pub const MAX_TRAIN_ROWS: u32 = 100_000;

/// The most rows × centres² a training may cost (its fits and its k-means
/// start each take about that many steps): measured, 2,000 rows with 400
/// centres train in about 2 s and 10,000 rows with 400 centres in 12 s.
/// 100,000 rows with 40 centres (the default) fit too.
pub const MAX_TRAIN_WORK: u64 = 320_000_000;

/// The largest `limit N` of an `fsa` item: the one of the `max_transitions`
/// setting, read from the settings table so that the number is written once.
pub fn max_limit() -> u32 {
    match crate::settings::setting_info("max_transitions").map(|s| s.kind) {
        Some(crate::settings::SettingKind::Int { max, .. }) => {
            u32::try_from(max).unwrap_or(u32::MAX)
        }
        // The table always has it; a fallback keeps this total.
        _ => 1_000_000,
    }
}

/// The most product states one property's proof may visit on one automaton
/// (`props::product`). A node is a stack of running automata (each frame's
/// state, and its own step count when its limit is below the trial's) with
/// the step count and the property's DFA state, so the search grows as
/// `limit × reachable stacks × DFA states`, and each node tries every
/// outcome of its state's skill: about 100 ns a node here, so the bound is
/// about 0.1 s of work. A proof that would visit more is E0475, never a
/// verdict.
pub const MAX_PROOF_NODES: usize = 1 << 20;

/// The most distinct atoms a property may use: its DFA reads `2^atoms`
/// letters, so the translation costs `DFA states × 2^atoms` progressions
/// (`props::dfa`).
pub const MAX_PROPERTY_ATOMS: usize = crate::props::dfa::MAX_PROPERTY_ATOMS;

/// The most states a property's DFA may have before it is minimised: the
/// translation stops there (E0473).
pub const MAX_DFA_STATES: usize = crate::props::dfa::MAX_DFA_STATES;
