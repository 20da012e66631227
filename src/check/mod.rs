//! Name resolution, types, the skill table, and lowering to IR.
