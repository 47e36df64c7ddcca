//! Benchmark (fem): to be written. Run: cargo bench --bench fem
fn main() {}
