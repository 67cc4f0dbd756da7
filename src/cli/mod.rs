//! The commands of the `wavepath` binary, one module each: its arguments and the function
//! that runs it.

mod common;
pub mod compare;
pub mod converge;
pub mod r#gen;
pub mod merge;
pub mod plot;
pub mod rays;
pub mod render;
