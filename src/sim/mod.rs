//! The interpreter of IR: world draws, skill bodies, rewards, builtins.
