//! The front end: source text -> checked syntax tree. Knows nothing of SSA or intervals.

pub mod ast;
pub mod diagnostic;
pub mod parser;
pub mod source;
