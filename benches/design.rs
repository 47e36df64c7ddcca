//! Benchmark (design): to be written. Run: cargo bench --bench design
fn main() {}
