//! Integration tests of the engine (physics and numerics). One binary, modules by topic.

mod util;

mod conservation;
mod linear_growth;
mod linear_theory;
