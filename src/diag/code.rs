//! The registry of diagnostic codes: every code fsac can emit, its severity and title.
//!
//! Codes are never renumbered and never reused. A code that is no longer
//! emitted stays here, and its page in `docs/errors/` says so. Ranges:
//! E00xx syntax, E01xx names and modules, E02xx types, E03xx skills and slots,
//! E04xx automata, E05xx evolve settings and models, E06xx run time,
//! E07xx tools: diff and language server,
//! E08xx export and the runtime bridge (`fsac export`, `fsac serve`),
//! W0xxx warnings (same hundreds as the errors they accompany).

use super::Severity;

macro_rules! codes {
    ($($name:ident = $code:literal, $sev:ident, $title:literal;)*) => {
        /// A stable diagnostic code. `Code::as_str` gives its spelling (`E0101`).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Code {
            $($name,)*
        }

        impl Code {
            /// Every code, in registry order.
            pub const ALL: &'static [Code] = &[$(Code::$name,)*];

            pub fn as_str(self) -> &'static str {
                match self {
                    $(Code::$name => $code,)*
                }
            }

            /// One line saying what the code is about.
            pub fn title(self) -> &'static str {
                match self {
                    $(Code::$name => $title,)*
                }
            }

            pub fn severity(self) -> Severity {
                match self {
                    $(Code::$name => Severity::$sev,)*
                }
            }

            pub fn parse(text: &str) -> Option<Code> {
                let text = text.trim().to_ascii_uppercase();
                Code::ALL.iter().copied().find(|c| c.as_str() == text)
            }
        }
    };
}

codes! {
    // ---- E00xx: syntax (owned by src/syntax) ----
    SyntaxError = "E0001", Error, "the text does not follow the grammar";
    NestingTooDeep = "E0002", Error, "expressions nested too deeply";
    InvalidNumber = "E0003", Error, "a number literal that cannot be read";

    // ---- E01xx: names and modules (owned by src/check) ----
    UnknownName = "E0101", Error, "a name that is not defined";
    DuplicateDefinition = "E0102", Error, "a name defined twice";
    ModuleNotFound = "E0103", Error, "a `use` that names a file that cannot be read";
    CyclicUse = "E0104", Error, "files that `use` each other in a cycle";
    RecursiveFn = "E0105", Error, "a function that calls itself, directly or not";
    UnknownImport = "E0106", Error, "a `use` that names an item its file does not define";
    NoWorld = "E0107", Error, "a world field used where no world is in scope";
    SeveralWorlds = "E0108", Error, "a world field used where several worlds are in scope";
    FieldNotYetDrawn = "E0109", Error, "a world initialiser that uses a field drawn after it";
    ExitOutsideReward = "E0110", Error, "`exit` used outside a reward";
    WrongKindOfItem = "E0111", Error, "a name that refers to the wrong kind of item";
    ProjectNotFound = "E0120", Error, "a `project` line naming a folder that cannot be used";
    ProjectMismatch = "E0121", Error, "files checked together that name different project folders";
    DuplicateProject = "E0122", Error, "a file with more than one `project` line";

    // ---- E02xx: types (owned by src/check) ----
    TypeMismatch = "E0201", Error, "a value of the wrong type";
    WrongArgCount = "E0202", Error, "a call with more arguments than parameters";
    UnknownArgName = "E0203", Error, "a named argument the callee does not have";
    MissingArg = "E0204", Error, "a call that leaves a parameter without a value";
    DuplicateArg = "E0205", Error, "a call that gives a parameter two values";
    PositionalAfterNamed = "E0206", Error, "a positional argument after a named one";
    NotIndexable = "E0207", Error, "indexing a value that is not a vector";
    IndexOutOfBounds = "E0208", Error, "a constant index outside the vector";
    NotARecord = "E0209", Error, "field access on a value that is not a record";
    UnknownField = "E0210", Error, "a record field that does not exist";
    EmptyVector = "E0211", Error, "a vector type or literal of length zero";
    NotConstant = "E0212", Error, "a value that must be known before the run but is not";
    UnknownMethod = "E0213", Error, "a method that the value does not have";
    RecursiveType = "E0214", Error, "a record type that contains itself";
    NotAssignable = "E0215", Error, "an assignment to something that cannot be assigned";
    IncompatibleBranches = "E0216", Error, "`if` and `else` branches of different types";
    ValueTooWide = "E0217", Error, "a type or value wider than the largest value fsac runs";
    FrameTooWide = "E0218", Error, "a world or body whose fields or locals together are too wide";
    IntOutOfRange = "E0219", Error, "an `int` constant outside ±2^53, where it would not be exact";
    ArrayLenNotConstant = "E0220", Error, "an array length that is not a whole number or an `int` constant";
    OutsideLoop = "E0221", Error, "`break` or `continue` outside a `for` loop";
    NotIterable = "E0222", Error, "a `for` over a value that is not an array";
    LoopBoundNotInt = "E0223", Error, "a `for` range whose bounds are not `int`s";
    ArrayLenMismatch = "E0224", Error, "two arrays of different lengths where one length is needed";
    DuplicateVariant = "E0225", Error, "an `enum` that names one variant twice";
    EmptyEnum = "E0226", Error, "an `enum` without variants";
    AssignThroughLoopCopy = "E0230", Error, "an assignment to a field or element of a `for` loop's variable, a copy of the array's element";
    UnknownVariant = "E0227", Error, "`Enum.name` where the enum has no variant `name`";
    CallChainTooWide = "E0250", Error, "a chain of calls whose frames together are wider than a run holds";

    // ---- E03xx: skills and slots (owned by src/check) ----
    BadRange = "E0301", Error, "a parameter range whose low end is not below its high end";
    WorldAssignOutsideSkill = "E0302", Error, "a world field assigned outside a skill body";
    SlotNotWritten = "E0303", Error, "a slot assigned by a skill that does not declare it in `writes`";
    SlotNotRead = "E0304", Error, "a slot read by a skill that does not declare it in `reads`";
    UncheckedSlotRead = "E0305", Error, "a slot read without handling the empty case";
    LetElseFallsThrough = "E0306", Error, "a `let ... else` block that does not end in `return`";
    MissingOutcome = "E0307", Error, "a skill body that can end without an outcome";
    NotAnOutcome = "E0308", Error, "a skill body that returns something other than an outcome";
    ForeignOutcome = "E0309", Error, "an outcome that the skill does not declare";
    DuplicateOutcome = "E0310", Error, "an outcome declared twice";
    UnknownParamKind = "E0311", Error, "a skill parameter of a kind fsac does not know";
    BadCtrnn = "E0312", Error, "a `ctrnn` parameter with missing, unknown or invalid arguments";
    SettleWidth = "E0313", Error, "a `settle` input whose width is not the network's input count";
    ReturnOutsideBody = "E0314", Error, "`return` where there is nothing to return from";
    WorldMismatch = "E0315", Error, "a skill or reward acting on another world than the program's";
    NotASlot = "E0316", Error, "`reads` or `writes` naming something that is not a slot";
    SlotTypeMismatch = "E0317", Error, "a reused automaton and the skills beside it using slots of one name but different types";
    TooManyGenes = "E0318", Error, "a skill whose parameters take too many genes";
    BadIntParam = "E0320", Error, "an `int in a..b` parameter whose bounds are not whole numbers or are reversed";
    NotAParamKind = "E0321", Error, "a skill parameter whose type is not one evolution can set";
    RobotSkillNetwork = "E0340", Error, "a robot skill with a network parameter";
    RobotSkillWithoutBody = "E0341", Error, "a robot skill without a body to simulate it";

    // ---- E04xx: automata (owned by src/check) ----
    MissingTransition = "E0401", Error, "a wired outcome of a state with no transition";
    DuplicateTransition = "E0402", Error, "a wired outcome of a state with two transitions";
    UnknownTransitionOutcome = "E0403", Error, "a transition on an outcome the state's skill does not wire";
    UnknownState = "E0404", Error, "a transition or `start` naming a state that does not exist";
    UnknownExit = "E0405", Error, "`-> exit` naming an outcome the automaton does not declare";
    UndeclaredSkillExit = "E0406", Error, "a skill exit that the automaton does not declare";
    GeneCount = "E0407", Error, "a list of parameter values of the wrong length";
    GeneOutOfRange = "E0408", Error, "a gene outside [0, 1] (in a file in the gene format; values are in units, see E0420)";
    NotAGeneList = "E0409", Error, "a state argument that is not a value, or not the list of numbers its parameter takes";
    MissingGenes = "E0410", Error, "a state that gives no value for a parameter";
    UnknownGeneParam = "E0411", Error, "a state argument naming a parameter the skill does not have";
    BadLimit = "E0412", Error, "a transition limit below 1 or too large";
    RecursiveAutomaton = "E0413", Error, "an automaton that runs itself, directly or through others";
    AutomataTooDeep = "E0414", Error, "automata that run automata nested deeper than fsac runs";
    ParamValueOutOfRange = "E0420", Error, "a state's parameter value outside the parameter's declared range";
    WrongValueKind = "E0421", Error, "a state's parameter value of the wrong kind (a real for an int, a number for a bool or a choice, a list for a real), or a file in the gene format";
    UnknownFileFormat = "E0423", Error, "a file whose `fsac format` line names a format this fsac does not read";
    ReservedOutcome = "E0450", Error, "an outcome or exit named `timeout` or `fault`, the endings fsac itself gives a run";
    UnknownSuccessExit = "E0460", Error, "a `success` line or setting naming an exit the automaton does not have";
    PropertyOutcome = "E0470", Error, "a property atom `Skill.outcome` naming an outcome the skill does not declare";
    PropertyState = "E0471", Error, "a property atom `state S` naming no state of the automaton it is proved on";
    PropertyExit = "E0472", Error, "a property atom `exit NAME` naming an exit the automaton cannot reach";
    IllFormedProperty = "E0473", Error, "a property fsac cannot translate: a bound below 1 or too large, too many atoms, too large an automaton";
    PropertyRefuted = "E0474", Error, "an automaton with a trace that violates a property it `satisfies`";
    PropertyNotProved = "E0475", Error, "a property whose proof would search more of the automaton than a proof may";

    // ---- E05xx: evolve settings and models (owned by src/check) ----
    UnknownSetting = "E0501", Error, "an `evolve` setting fsac does not know";
    SettingKindMismatch = "E0502", Error, "an `evolve` setting with a value of the wrong kind";
    SettingOutOfBounds = "E0503", Error, "an `evolve` setting outside its allowed range";
    DuplicateSetting = "E0504", Error, "an `evolve` setting given twice";
    MissingSetting = "E0505", Error, "an `evolve` item without a required setting";
    BadModel = "E0506", Error, "a `model` of unknown kind or with invalid arguments";
    GenerationTooLarge = "E0550", Error, "an `evolve` item whose first generation would not fit in memory";
    EvolveWithoutExit = "E0560", Error, "an `evolve` item whose skills have no `exit` outcome, so no automaton of them can end";
    SeedDoesNotFit = "E0580", Error, "a `--from` automaton that does not fit the `evolve` item's skills";
    TooManyMetrics = "E0561", Error, "more `metric` items than fsac reports for one program";

    // ---- E06xx: run time (owned by src/sim) ----
    RejectExhausted = "E0601", Error, "a world whose `reject if` rejects every draw";
    IndexOutOfRange = "E0602", Error, "an index outside its vector at run time";
    NonFiniteValue = "E0603", Error, "a value that is not a finite number where one is required";
    DivisionByZero = "E0604", Error, "integer division or remainder by zero";
    NetworkInputOutOfRange = "E0605", Error, "a network input that is not a number in [0, 1]";
    InvalidArgument = "E0606", Error, "a builtin argument outside what the builtin accepts";
    MalformedIr = "E0607", Error, "a lowered program the interpreter cannot run (an internal error)";
    NotRunnable = "E0608", Error, "a feature the interpreter does not run yet";
    AutomatonMismatch = "E0609", Error, "an automaton that does not fit the program it runs on";
    LoopTooLong = "E0610", Error, "a `for` loop asked to run more iterations than a loop may";
    StepBudget = "E0650", Error, "a trial that took more steps (loop iterations and calls) than a trial may";
    RobotStopped = "E0660", Error, "a trial the robot side ended (a protocol error, a time-out, a closed pipe, a cancel)";

    // ---- E07xx: tools: diff and language server (owned by src/diff, src/lsp) ----
    DiffNotAnAutomaton = "E0700", Error, "`fsac diff` given a file that declares no automaton to compare";
    DiffSeveralAutomata = "E0701", Error, "`fsac diff` given a file with several automata and no `--name`";
    DiffDifferentWorlds = "E0702", Error, "`fsac diff` given two automata that run in different worlds";

    // ---- E08xx: export and the runtime bridge (owned by src/export, src/bridge) ----
    ExportUnexpressible = "E0800", Error, "an automaton with a construct the export target cannot express";

    // ---- W0xxx: warnings ----
    UnusedImport = "W0101", Warning, "an imported name that is never used";
    IntDivisionAsReal = "W0201", Warning, "an integer division whose result is used as a real";
    SeparateSlots = "W0301", Warning, "a reused automaton and the skills beside it using two different slots of one name";
    UnreachableState = "W0401", Warning, "a state that no transition reaches from the start";
    PropertyRefutedWarning = "W0474", Warning, "an automaton with a trace that violates a `warn property` it `satisfies`";
    MonitoredNotEnforced = "W0476", Warning, "a monitored property (a `world(...)` atom) in an `evolve` item's `satisfies`: the search cannot enforce it";
}
