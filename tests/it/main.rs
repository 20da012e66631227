//! Integration tests of fsac, one module per area.

mod check;
mod evolve;
