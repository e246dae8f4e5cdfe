//! report

pub mod selection;
pub mod table;
