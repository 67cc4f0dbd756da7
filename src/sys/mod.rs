//! What wavepath asks of the operating system: files replaced whole or not at all
//! ([`atomic_file`]) and never over an input ([`inputs_and_outputs`]), the allocator's huge pages ([`huge_pages`]), and the process's memory
//! use ([`memory`]).

pub mod atomic_file;
pub mod huge_pages;
pub mod inputs_and_outputs;
pub mod memory;
