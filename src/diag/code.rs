//! The registry of diagnostic codes: every code fsac can emit, its severity and title.
//!
//! Codes are never renumbered and never reused. A code that is no longer
//! emitted stays here, and its page in `docs/errors/` says so. Ranges:
//! E00xx syntax, E01xx names and modules, E02xx types, E03xx skills and slots,
//! E04xx automata, E05xx evolve settings and models, E06xx run time,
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

    // ---- E02xx: types (owned by src/check) ----
    TypeMismatch = "E0201", Error, "a value of the wrong type";

    // ---- E03xx: skills and slots (owned by src/check) ----
    BadRange = "E0301", Error, "a parameter range whose low end is not below its high end";

    // ---- E04xx: automata (owned by src/check) ----
    MissingTransition = "E0401", Error, "a wired outcome of a state with no transition";

    // ---- E05xx: evolve settings and models (owned by src/check) ----
    UnknownSetting = "E0501", Error, "an `evolve` setting fsac does not know";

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

    // ---- W0xxx: warnings ----
    UnusedImport = "W0101", Warning, "an imported name that is never used";
    UnreachableState = "W0401", Warning, "a state that no transition reaches from the start";
}
