//! The `lusar` command-line tool.
fn main() {}
