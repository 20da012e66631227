//! Writers of automata: DOT, the fitness chart, and the robot runtimes
//! (SMACH, BehaviorTree.CPP, SCXML, YASMIN; `runtime` is what they see).
pub mod bt;
pub mod dot;
pub mod plot;
pub mod runtime;
pub mod scxml;
pub mod smach;
pub mod yasmin;
