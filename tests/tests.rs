//! Integration tests of the engine (physics and numerics). One binary, modules by topic.

mod util;

mod adaptive;
mod blowup;
mod cell;
mod conservation;
mod convergence;
mod docs;
mod extremes;
mod fv;
mod golden;
mod linear_growth;
mod linear_theory;
mod models;
mod properties;
mod restart;
mod scenes;
mod soak;
mod three_d;
mod turnover;
mod two_d;
