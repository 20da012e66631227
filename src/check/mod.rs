//! Name resolution, types, the skill table, and lowering to IR.

pub mod ir;
pub mod rbf;
