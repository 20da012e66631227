//! Random streams: every random draw comes from a stream derived from the run seed and a path.
