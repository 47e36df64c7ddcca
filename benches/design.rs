//! Benchmark of the whole design loop on the bundled prototype: time per stage.
//! Run: `cargo bench --bench design` (release). Prints a table; asserts nothing.

use stiffact::design::evaluate::{evaluate, EvalOptions};
use stiffact::design::input::DesignInput;

fn main() {
    let path = "geometries/prototype.toml";
    let text = std::fs::read_to_string(path).expect("run from the crate root");
    let input = DesignInput::from_text(&text, path).expect("the bundled prototype is valid");
    let runs = 3;
    let mut per_stage: Vec<(String, Vec<f64>)> = Vec::new();
    let mut totals = Vec::new();
    for _ in 0..runs {
        let t0 = std::time::Instant::now();
        let e = evaluate(&input, text.as_bytes(), EvalOptions::REPORT, None, &|_| {})
            .expect("prototype evaluates");
        totals.push(t0.elapsed().as_secs_f64());
        for t in &e.timings {
            match per_stage.iter_mut().find(|(s, _)| *s == t.stage) {
                Some((_, v)) => v.push(t.seconds),
                None => per_stage.push((t.stage.clone(), vec![t.seconds])),
            }
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    println!(
        "stiffact design {path}: median of {runs} runs, {} threads",
        rayon::current_num_threads()
    );
    println!("{:<18} {:>10}", "stage", "seconds");
    for (s, v) in per_stage.iter_mut() {
        println!("{:<18} {:>10.3}", s, median(v));
    }
    println!("{:<18} {:>10.3}", "total", median(&mut totals));
}
