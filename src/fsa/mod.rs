//! Automata: the model (states, transitions, skill signatures) and its emission as syntax.

pub mod emit;
pub mod format;
pub mod model;
pub mod param;
pub mod view;

pub use model::{Fsa, SkillId, SkillSig, State, Target};
pub use param::{ParamKind, Value};
pub use view::View;
