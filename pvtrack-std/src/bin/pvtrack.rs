//! The `pvtrack` command line.
fn main() {}
