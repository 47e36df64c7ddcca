//! Benchmark (mesh): to be written. Run: cargo bench --bench mesh
fn main() {}
