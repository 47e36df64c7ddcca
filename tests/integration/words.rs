//! The tree reads without the project's tracker: no file of `src/`, `tests/`, `validation/`,
//! `geometries/`, `benches/`, nor `README.md` or `CHANGELOG.md`, uses the tracker's words for
//! its tickets and working periods, or "item" with a number. Code, docs and output name the
//! property, the validation section or the file instead; history goes to `CHANGELOG.md`, dated.

use std::path::{Path, PathBuf};

/// The forbidden words, lower case (spelled in pieces so this file passes its own check).
fn forbidden() -> [String; 4] {
    let (t, s) = (["iss", "ue"].concat(), ["sess", "ion"].concat());
    [t.clone(), t + "s", s.clone(), s + "s"]
}

/// The tracker words of `text`: (1-based line, the words), in order.
fn tracker_words(text: &str) -> Vec<(usize, String)> {
    let words = forbidden();
    let item = ["it", "em"].concat();
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let tokens: Vec<String> = line
            .split(|c: char| !c.is_alphanumeric())
            .filter(|t| !t.is_empty())
            .map(str::to_lowercase)
            .collect();
        for (i, t) in tokens.iter().enumerate() {
            let numbered_item = (*t == item || *t == format!("{item}s"))
                && tokens
                    .get(i + 1)
                    .is_some_and(|n| n.chars().all(|c| c.is_ascii_digit()));
            if words.contains(t) || numbered_item {
                let next = tokens.get(i + 1).map_or("", String::as_str);
                out.push((k + 1, format!("{t} {next}").trim_end().to_string()));
            }
        }
    }
    out
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.push(p);
        }
    }
}

#[test]
fn the_word_check_finds_planted_tracker_words_and_spares_ordinary_ones() {
    let planted = format!(
        "fine line\nas in {} 3, see {} 4\n{} 12 of the plan\nan {} of the list; items",
        ["iss", "ue"].concat(),
        ["Sess", "ion"].concat(),
        ["It", "em"].concat(),
        ["it", "em"].concat()
    );
    let found = tracker_words(&planted);
    let lines: Vec<usize> = found.iter().map(|(l, _)| *l).collect();
    assert_eq!(lines, [2, 2, 3], "{found:?}");
}

#[test]
fn no_tracker_words_in_the_tree() {
    let root = super::util::root();
    let mut all = Vec::new();
    for dir in ["src", "tests", "validation", "geometries", "benches"] {
        files(&root.join(dir), &mut all);
    }
    all.extend(["README.md", "CHANGELOG.md"].map(|f| root.join(f)));
    let mut hits = Vec::new();
    let mut read = 0;
    for f in &all {
        // Binary files (PNG, fonts) are not text.
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        read += 1;
        for (line, words) in tracker_words(&text) {
            let rel = f.strip_prefix(&root).unwrap().display().to_string();
            hits.push(format!("{rel}:{line}: {words}"));
        }
    }
    assert!(read > 100, "only {read} text files read");
    assert!(
        hits.is_empty(),
        "tracker words (name the property, the validation section or the file instead; \
         history goes to CHANGELOG.md):\n{}",
        hits.join("\n")
    );
}
