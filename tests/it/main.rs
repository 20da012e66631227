//! Integration tests of fsac, one module per area.

mod evolve;
mod sim;
