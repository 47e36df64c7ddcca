//! The crate's modules depend on each other one way, read from the source: every `crate::`,
//! `super::` and `self::` path outside comments (grouped imports included) in every file of
//! `src/` is resolved to the module it names, so a new back-reference fails here.
//!
//! - **Layers** ([`LAYERS`]): geometry, materials -> mesh -> fem -> mechanics -> servo ->
//!   design -> report -> cli. A module uses only its own layer and the layers before it.
//!   Today's exceptions are listed in [`KNOWN_VIOLATIONS`], each with why it remains; an entry
//!   that no longer matches the source fails too, so the list shrinks as the code is fixed.
//! - **No cycles** between the top-level modules, nor between the files (submodules) of any
//!   one folder.
//! - **Sizes**: no library file over [`MAX_FILE_LINES`] lines outside its test items, no
//!   function outside them over [`MAX_FN_LINES`] lines (a longer one is cut into named steps,
//!   a longer file at its seams into a folder of one concern per file).
//! - **One typed input**: a geometry's TOML table (`Geometry::raw`) is read only by the
//!   modules that edit the document ([`RAW_DOCUMENT_READERS`]); every other reader reads the
//!   typed document (`Geometry::doc`) or the typed fields.
//!
//! The rules are about the library: test modules (`#[cfg(test)] mod tests`, inline or a file)
//! may use any module, as a test of a lower layer sometimes builds its input with a higher one.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layer order, lowest first. `schema` (the serde mirror of the geometry file), `limits` (the
/// plausibility table every reader checks against), `case` (a validation case's result row) and
/// `format` (the one rule by which numbers are written for people) are plain data and pure
/// functions that every stage may read; `validation`
/// runs every stage's validation cases, beside `design`.
const LAYERS: &[&[&str]] = &[
    &["schema", "case", "limits", "format"],
    &["geometry", "materials"],
    &["mesh"],
    &["fem"],
    &["mechanics"],
    &["servo"],
    &["design", "validation"],
    &["report"],
    &["cli"],
];

/// `error` is the crate-level sum of every stage's error (`crate::Error`): it names every
/// stage (its variants wrap their errors), and it may be named from this layer up, where the
/// stages are orchestrated. Below it each stage returns its own typed error.
const ERROR_NAMED_FROM: &str = "design";

/// Uses that break the layer order today: (file under `src/`, the module it names, why it
/// remains). Remove an entry with the code that needed it.
const KNOWN_VIOLATIONS: &[(&str, &str, &str)] = &[];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// A module path from the crate root: `["fem", "transient", "solver"]`.
type ModPath = Vec<String>;

/// A file of the library: its path under `src/` (`/`-separated), its module path and its
/// code without comments and without its inline test modules.
struct SourceFile {
    rel: String,
    module: ModPath,
    code: String,
}

/// `code` cut into (module path, code) parts: the file's own and each inline module's
/// (`mod tests { ... }`, written by rustfmt from a line `mod NAME {` to a line `}`).
fn inline_parts(module: &ModPath, code: &str) -> Vec<(ModPath, String)> {
    let mut parts = vec![(module.clone(), String::new())];
    let mut inside = false;
    for line in code.lines() {
        let opening = line
            .trim_start_matches("pub ")
            .strip_prefix("mod ")
            .and_then(|r| r.strip_suffix(" {"))
            .filter(|name| name.chars().all(|c| c.is_alphanumeric() || c == '_'));
        if let (false, Some(name)) = (inside, opening) {
            let mut m = module.clone();
            m.push(name.to_string());
            parts.push((m, String::new()));
            inside = true;
        } else if inside && line == "}" {
            parts.push((module.clone(), String::new()));
            inside = false;
        } else {
            let part = &mut parts.last_mut().unwrap().1;
            part.push_str(line);
            part.push('\n');
        }
    }
    parts
}

/// The modules declared `#[cfg(test)] mod NAME;` in `code` (test modules in files of their own).
fn test_module_files(code: &str) -> Vec<String> {
    let lines: Vec<&str> = code.lines().map(str::trim).collect();
    lines
        .windows(2)
        .filter(|w| w[0] == "#[cfg(test)]")
        .filter_map(|w| {
            w[1].trim_start_matches("pub(crate) ")
                .strip_prefix("mod ")?
                .strip_suffix(';')
                .map(str::to_string)
        })
        .collect()
}

/// Every `.rs` file of `src/` but the test modules in files of their own (`#[cfg(test)] mod
/// tests;`): (path under `src/`, `/`-separated; module path; text).
fn library_texts() -> Vec<(String, ModPath, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut out = Vec::new();
    let mut test_modules = BTreeSet::new();
    for f in files {
        let rel = f
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let mut module: ModPath = rel
            .trim_end_matches(".rs")
            .split('/')
            .map(str::to_string)
            .collect();
        if module.last().is_some_and(|m| m == "mod") {
            module.pop();
        }
        let text = std::fs::read_to_string(&f).unwrap();
        for name in test_module_files(&text) {
            let mut m = module.clone();
            m.push(name);
            test_modules.insert(m);
        }
        out.push((rel, module, text));
    }
    out.retain(|(_, m, _)| !test_modules.contains(m));
    out
}

/// Every library file of `src/` (not the crate roots: `lib.rs` declares the modules, `main.rs`
/// is the binary; not the test modules).
fn source_files() -> Vec<SourceFile> {
    let out: Vec<SourceFile> = library_texts()
        .into_iter()
        .filter(|(rel, _, _)| rel != "lib.rs" && rel != "main.rs")
        .map(|(rel, module, text)| {
            let code = inline_parts(&module, &strip_comments(&text))
                .into_iter()
                .filter(|(m, _)| *m == module)
                .map(|(_, c)| c)
                .collect();
            SourceFile { rel, module, code }
        })
        .collect();
    assert!(
        !out.iter().any(|f| f.rel == "fem/tests.rs") && out.iter().any(|f| f.rel == "fem/mod.rs"),
        "fem/tests.rs is a test module"
    );
    out
}

fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paths after every `KEYWORD::` in `code` (`crate`, `super` or `self`), as segments; a
/// grouped import (`crate::{a::B, c}`) gives one path per top-level item of the group.
fn paths_after(code: &str, keyword: &str) -> Vec<Vec<String>> {
    let pattern = format!("{keyword}::");
    let segments = |s: &str| -> Vec<String> {
        let mut out = Vec::new();
        let mut rest = s.trim_start();
        loop {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if name.is_empty() {
                break;
            }
            rest = &rest[name.len()..];
            out.push(name);
            match rest.strip_prefix("::") {
                Some(r) if !r.starts_with('{') => rest = r,
                _ => break,
            }
        }
        out
    };
    let mut out = Vec::new();
    for (i, _) in code.match_indices(&pattern) {
        // A whole word: not the tail of `$crate`, `my_crate` or `super_x`.
        let before = code[..i].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let rest = &code[i + pattern.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // Top-level items of the group, up to its closing brace.
            let (mut depth, mut item, mut items) = (0usize, String::new(), Vec::new());
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => items.push(std::mem::take(&mut item)),
                    _ => {}
                }
                if depth == 0 && c != ',' && c != '}' {
                    item.push(c);
                }
            }
            items.push(item);
            out.extend(items.iter().map(|it| segments(it)));
        } else {
            out.push(segments(rest));
        }
    }
    out
}

/// The module a path names: from `base`, each `super` goes up, `self` stays, and names are
/// followed while they are modules (the rest names items inside the last one).
fn resolve(modules: &BTreeSet<ModPath>, base: &[String], segments: &[String]) -> ModPath {
    let mut path = base.to_vec();
    for s in segments {
        match s.as_str() {
            "super" => {
                path.pop();
            }
            "self" => {}
            name => {
                let mut next = path.clone();
                next.push(name.to_string());
                if modules.contains(&next) {
                    path = next;
                } else {
                    break;
                }
            }
        }
    }
    path
}

/// The top-level module of a `crate::` path's first segment (`crate::Error`, re-exported at
/// the crate root, is `error`).
fn top_level(first: &str) -> Option<String> {
    match first {
        "" | "self" => None,
        "Error" => Some("error".to_string()),
        n => Some(n.to_string()),
    }
}

/// For each file: the top-level modules its code names (`crate::X`, `crate::Error`).
fn top_level_uses(files: &[SourceFile]) -> BTreeMap<String, BTreeSet<String>> {
    let mut uses = BTreeMap::new();
    for f in files {
        let names: BTreeSet<String> = paths_after(&f.code, "crate")
            .iter()
            .filter_map(|p| top_level(p.first().map_or("", String::as_str)))
            .filter(|t| *t != f.module[0])
            .collect();
        uses.insert(f.rel.clone(), names);
    }
    uses
}

/// The graph between the children of each folder (`[]` for the top level), from every file's
/// resolved `crate::`, `super::` and `self::` paths: an edge a -> b when code inside child a
/// names something inside its sibling b. Uses of a parent or a child (a folder's `mod.rs`
/// re-exporting its files, `super::Item` of the folder's own items) are not edges.
fn folder_graphs(files: &[SourceFile]) -> BTreeMap<ModPath, BTreeMap<String, BTreeSet<String>>> {
    let modules: BTreeSet<ModPath> = files.iter().map(|f| f.module.clone()).collect();
    let mut graphs: BTreeMap<ModPath, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for f in files {
        let parent = &f.module[..f.module.len() - 1];
        let mut targets: Vec<ModPath> = Vec::new();
        for p in paths_after(&f.code, "crate") {
            if p.first().is_some_and(|s| s == "Error") {
                targets.push(vec!["error".to_string()]);
            } else {
                targets.push(resolve(&modules, &[], &p));
            }
        }
        for p in paths_after(&f.code, "super") {
            targets.push(resolve(&modules, parent, &p));
        }
        for p in paths_after(&f.code, "self") {
            targets.push(resolve(&modules, &f.module, &p));
        }
        for t in targets {
            let common = f.module.iter().zip(&t).take_while(|(a, b)| a == b).count();
            if common < f.module.len() && common < t.len() {
                let folder = f.module[..common].to_vec();
                let (a, b) = (f.module[common].clone(), t[common].clone());
                graphs
                    .entry(folder)
                    .or_default()
                    .entry(a)
                    .or_default()
                    .insert(b);
            }
        }
    }
    graphs
}

#[test]
fn paths_are_read_from_single_and_grouped_imports_and_resolved_to_modules() {
    let code = "use crate::geometry::Geometry;\nuse crate::{mesh::{self, Mesh},\n fem};\n\
                fn f() -> crate::Error {}\nuse super::{field::A, B};\nmacro_rules! m { () => { $crate::x } }";
    let p = paths_after(code, "crate");
    let firsts: Vec<&str> = p.iter().map(|s| s[0].as_str()).collect();
    assert_eq!(firsts, ["geometry", "mesh", "fem", "Error"]);
    assert_eq!(p[0], ["geometry", "Geometry"]);
    assert_eq!(paths_after(code, "super"), [vec!["field", "A"], vec!["B"]]);
    let m = |s: &str| -> ModPath { s.split('/').map(str::to_string).collect() };
    let modules: BTreeSet<ModPath> = [m("fem"), m("fem/transient"), m("fem/transient/field")]
        .into_iter()
        .collect();
    let seg = |s: &str| -> Vec<String> { s.split("::").map(str::to_string).collect() };
    // super:: from fem/transient/solver.rs is fem/transient.
    assert_eq!(
        resolve(&modules, &m("fem/transient"), &seg("field::Thing")),
        m("fem/transient/field")
    );
    assert_eq!(
        resolve(&modules, &m("fem/transient"), &seg("super::Item")),
        m("fem")
    );
    assert_eq!(resolve(&modules, &[], &seg("fem::problem::x")), m("fem"));
}

#[test]
fn test_modules_are_found_inline_and_in_files_of_their_own() {
    assert_eq!(
        test_module_files("pub mod a;\n#[cfg(test)]\nmod tests;\n"),
        ["tests"]
    );
    let m: ModPath = vec!["design".into(), "evaluate".into()];
    let code = "use super::a;\n#[cfg(test)]\nmod tests {\n    use super::super::b;\n}\nfn x() {}\n";
    let parts = inline_parts(&m, code);
    let paths: Vec<String> = parts.iter().map(|(p, _)| p.join("/")).collect();
    assert_eq!(
        paths,
        [
            "design/evaluate",
            "design/evaluate/tests",
            "design/evaluate"
        ]
    );
    assert!(parts[1].1.contains("super::super::b") && parts[2].1.contains("fn x"));
}

/// A cycle in `graph`, if any (depth-first search).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, BTreeSet<String>>,
        node: &str,
        stack: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(pos) = stack.iter().position(|n| n == node) {
            let mut c = stack[pos..].to_vec();
            c.push(node.to_string());
            return Some(c);
        }
        if done.contains(node) {
            return None;
        }
        stack.push(node.to_string());
        for next in g.get(node).into_iter().flatten() {
            if let Some(c) = visit(g, next, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for start in graph.keys() {
        if let Some(c) = visit(graph, start, &mut Vec::new(), &mut done) {
            return Some(c);
        }
    }
    None
}

#[test]
fn the_cycle_finder_finds_a_planted_cycle() {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let edge = |g: &mut BTreeMap<String, BTreeSet<String>>, a: &str, b: &str| {
        g.entry(a.into()).or_default().insert(b.into());
    };
    edge(&mut g, "cli", "design");
    edge(&mut g, "design", "geometry");
    edge(&mut g, "geometry", "schema");
    assert_eq!(find_cycle(&g), None);
    edge(&mut g, "schema", "design");
    let c = find_cycle(&g).expect("the planted cycle");
    assert!(
        c.contains(&"schema".to_string()) && c.first() == c.last(),
        "{c:?}"
    );
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The uses of `uses` (file -> top-level modules named) that break the layer order:
/// (file, module named).
fn layer_violations(uses: &BTreeMap<String, BTreeSet<String>>) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for (file, names) in uses {
        let own = file.split('/').next().unwrap().trim_end_matches(".rs");
        if own == "error" {
            continue;
        }
        let own_layer = layer_of(own).unwrap_or_else(|| {
            panic!("src/{file}: module `{own}` is in no layer: add it to LAYERS")
        });
        for n in names {
            let allowed = if n == "error" {
                own_layer >= layer_of(ERROR_NAMED_FROM).unwrap()
            } else {
                let layer = layer_of(n).unwrap_or_else(|| {
                    panic!("src/{file} names `{n}`, which is in no layer: add it to LAYERS")
                });
                layer <= own_layer
            };
            if !allowed {
                out.insert((file.clone(), n.clone()));
            }
        }
    }
    out
}

#[test]
fn the_layer_check_finds_a_planted_upward_use() {
    let mut uses: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    uses.entry("mesh/mod.rs".into())
        .or_default()
        .extend(["geometry".to_string(), "materials".to_string()]);
    uses.entry("design/study.rs".into())
        .or_default()
        .insert("error".to_string());
    assert!(layer_violations(&uses).is_empty());
    uses.get_mut("mesh/mod.rs").unwrap().insert("report".into());
    uses.entry("servo/tf.rs".into())
        .or_default()
        .insert("error".to_string());
    let v = layer_violations(&uses);
    assert_eq!(
        v,
        BTreeSet::from([
            ("mesh/mod.rs".to_string(), "report".to_string()),
            ("servo/tf.rs".to_string(), "error".to_string()),
        ])
    );
}

#[test]
fn modules_use_only_their_own_and_lower_layers_but_for_the_known_violations() {
    let files = source_files();
    let uses = top_level_uses(&files);
    assert!(
        uses.contains_key("geometry/mod.rs") && uses.contains_key("cli/mod.rs"),
        "{uses:?}"
    );
    let found = layer_violations(&uses);
    let known: BTreeSet<(String, String)> = KNOWN_VIOLATIONS
        .iter()
        .map(|(f, m, _)| (f.to_string(), m.to_string()))
        .collect();
    let new: Vec<_> = found.difference(&known).collect();
    assert!(
        new.is_empty(),
        "uses against the layer order {LAYERS:?} (file under src/, module named): {new:?}"
    );
    let fixed: Vec<_> = known.difference(&found).collect();
    assert!(
        fixed.is_empty(),
        "no longer violations: remove them from KNOWN_VIOLATIONS: {fixed:?}"
    );
}

#[test]
fn no_cycle_between_top_level_modules_nor_between_the_files_of_a_folder() {
    let graphs = folder_graphs(&source_files());
    let mut top = graphs.get(&Vec::new()).cloned().expect("top-level graph");
    assert!(
        top.contains_key("geometry") && top.contains_key("design"),
        "{top:?}"
    );
    // The crate error names every stage by construction (see ERROR_NAMED_FROM).
    top.remove("error");
    if let Some(c) = find_cycle(&top) {
        panic!("module cycle: {}\ngraph: {top:#?}", c.join(" -> "));
    }
    let cycles: Vec<String> = graphs
        .iter()
        .filter(|(f, _)| !f.is_empty())
        .filter_map(|(folder, g)| {
            find_cycle(g).map(|c| format!("src/{}: {}", folder.join("/"), c.join(" -> ")))
        })
        .collect();
    assert!(
        cycles.is_empty(),
        "cycles between the files of a folder:\n{}",
        cycles.join("\n")
    );
    // The folder graphs are read at all: a sibling edge known to exist.
    assert!(graphs[&vec!["design".to_string()]]["shard"].contains("point"));
}

/// A library file's length limit, in lines outside its test items (STYLE: files of a few
/// hundred lines, one concern each).
const MAX_FILE_LINES: usize = 800;

/// A library function's length limit, in lines from its `fn` line to its closing brace.
const MAX_FN_LINES: usize = 80;

/// The lines of `text` outside its test items, with their 1-based line numbers. A test item is
/// what follows a `#[cfg(test)]` line (at any indentation: `mod tests { .. }`, `mod tests;`, a
/// helper `fn`), up to its end as rustfmt writes it: the first line at the attribute's own
/// indentation that is `}` or ends with `;`.
fn non_test_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut lines = text.lines().enumerate();
    while let Some((k, line)) = lines.next() {
        if line.trim() != "#[cfg(test)]" {
            out.push((k + 1, line));
            continue;
        }
        let indent = &line[..line.len() - line.trim_start().len()];
        for (_, l) in lines.by_ref() {
            let at_indent = l
                .strip_prefix(indent)
                .is_some_and(|r| !r.starts_with(char::is_whitespace));
            if at_indent && !l.trim().starts_with("#[") && (l.trim() == "}" || l.ends_with(';')) {
                break;
            }
        }
    }
    out
}

/// The functions of `lines` (as [`non_test_lines`] gives them) with their length in lines:
/// (1-based line of `fn`, name, lines from the `fn` line to the closing brace at its
/// indentation). Declarations without a body (`fn f();` in a trait) are not functions here.
fn function_lengths(lines: &[(usize, &str)]) -> Vec<(usize, String, usize)> {
    let mut out = Vec::new();
    for (i, &(line_no, line)) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        let mut rest = trimmed;
        if let Some(r) = rest.strip_prefix("pub") {
            rest = match r.strip_prefix('(') {
                Some(scoped) => scoped.split_once(") ").map_or("", |(_, after)| after),
                None => r.strip_prefix(' ').unwrap_or(""),
            };
        }
        for qualifier in ["const ", "async ", "unsafe "] {
            rest = rest.strip_prefix(qualifier).unwrap_or(rest);
        }
        let Some(signature) = rest.strip_prefix("fn ") else {
            continue;
        };
        let name: String = signature
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if line.ends_with(';') || line.ends_with('}') {
            continue; // a declaration or a one-line function
        }
        let end = lines[i + 1..].iter().find_map(|&(n, l)| {
            let at_indent = l
                .strip_prefix(indent)
                .is_some_and(|r| !r.starts_with(char::is_whitespace));
            match (at_indent, l.trim()) {
                (true, "}") => Some(Some(n)),
                (true, t) if t.ends_with(';') => Some(None),
                _ => None,
            }
        });
        if let Some(Some(end)) = end {
            out.push((line_no, name, end - line_no + 1));
        }
    }
    out
}

#[test]
fn the_size_counter_skips_test_items_and_measures_functions_to_their_closing_brace() {
    let text = "\
pub(crate) fn short() -> u8 {
    1
}
trait T {
    fn declared(
        &self,
    ) -> u8;
    fn provided(&self) {
        let _ = 0;
    }
}
#[cfg(test)]
fn helper() {
    let _ = 0;
}
const fn one_line() -> u8 { 1 }
#[cfg(test)]
mod tests {
    fn inside() {}
}
pub fn after() {
    let _ = 0;
    let _ = 1;
}
";
    let lines = non_test_lines(text);
    assert_eq!(lines.len(), 16, "{lines:?}");
    assert!(lines
        .iter()
        .all(|(_, l)| !l.contains("helper") && !l.contains("inside")));
    let fns = function_lengths(&lines);
    let got: Vec<(&str, usize)> = fns.iter().map(|(_, n, len)| (n.as_str(), *len)).collect();
    assert_eq!(got, [("short", 3), ("provided", 3), ("after", 4)]);
    assert_eq!(fns[2].0, 21, "the line of `fn after` in the file");
}

#[test]
fn no_library_file_over_800_lines_nor_function_over_80_outside_tests() {
    let (mut long_files, mut long_fns) = (Vec::new(), Vec::new());
    let texts = library_texts();
    assert!(texts.iter().any(|(rel, _, _)| rel == "fem/mod.rs"));
    for (rel, _, text) in &texts {
        let lines = non_test_lines(text);
        if lines.len() > MAX_FILE_LINES {
            long_files.push(format!("src/{rel}: {} lines", lines.len()));
        }
        for (line, name, len) in function_lengths(&lines) {
            if len > MAX_FN_LINES {
                long_fns.push((len, format!("src/{rel}:{line} fn {name}: {len} lines")));
            }
        }
    }
    long_files.sort();
    long_fns.sort_by(|a, b| b.cmp(a));
    let long_fns: Vec<String> = long_fns.into_iter().map(|(_, s)| s).collect();
    assert!(
        long_files.is_empty() && long_fns.is_empty(),
        "files over {MAX_FILE_LINES} lines outside their test items ({}):\n{}\n\
         functions over {MAX_FN_LINES} lines outside tests ({}):\n{}",
        long_files.len(),
        long_files.join("\n"),
        long_fns.len(),
        long_fns.join("\n")
    );
}

/// The library files that read a geometry's TOML table (`Geometry::raw`, the document kept to
/// be edited by dotted path and validated again), each with why: (file under `src/`, why).
/// Every other file reads the typed document (`Geometry::doc`) or the typed fields. An entry
/// that no longer reads it fails too, so the list shrinks with the code. The check reads
/// names, not types: a field `raw` of another type is named otherwise.
const RAW_DOCUMENT_READERS: &[(&str, &str)] = &[
    (
        "geometry/mod.rs",
        "declares it; `with_tolerance` edits it (`--tolerance`)",
    ),
    ("design/input.rs", "`DesignInput::with_tolerance` edits it"),
    (
        "design/study.rs",
        "the Monte Carlo samples edit it (`tolerance::sample`)",
    ),
    (
        "cli/study.rs",
        "hands it to the study's grid (`design::study::run_grid`), which edits it",
    ),
    ("design/calibrate.rs", "the fit edits its parameters"),
    ("design/check_force.rs", "the fit edits its parameters"),
    (
        "design/shape.rs",
        "the optimiser's morph: its candidate values by dotted path, edited",
    ),
    (
        "design/size.rs",
        "the optimiser's point: the variables' values edited",
    ),
    (
        "design/design_model/mod.rs",
        "the optimiser's variables, read and edited by dotted path",
    ),
    (
        "design/sensitivities.rs",
        "the file values it perturbs, by dotted path",
    ),
    (
        "design/chain.rs",
        "the chain rule's moved file values, edited",
    ),
    (
        "design/evaluate.rs",
        "the report keeps the document as the record of its inputs",
    ),
];

/// The lines of `code` that read a field `raw` (`.raw` not followed by a name character).
fn raw_reads(code: &str) -> Vec<&str> {
    let name_char = |c: char| c.is_alphanumeric() || c == '_';
    code.lines()
        .filter(|l| {
            l.match_indices(".raw")
                .any(|(i, m)| !l[i + m.len()..].starts_with(name_char))
        })
        .map(str::trim)
        .collect()
}

#[test]
fn the_raw_reader_finds_reads_of_the_field_and_skips_longer_names() {
    let code = "let a = g.raw.clone();\nlet b = raw;\nlet c = x.raw_bytes;\n\
                let d = x.rawness;\nlet e = &geo.raw;\nf(&self.raw)\n";
    assert_eq!(
        raw_reads(code),
        [
            "let a = g.raw.clone();",
            "let e = &geo.raw;",
            "f(&self.raw)"
        ]
    );
}

#[test]
fn geometry_tables_are_read_only_by_the_modules_that_edit_the_document() {
    let files = source_files();
    assert!(files.iter().any(|f| f.rel == "cli/mesh.rs"));
    let allowed: BTreeSet<&str> = RAW_DOCUMENT_READERS.iter().map(|(f, _)| *f).collect();
    let mut outside = Vec::new();
    let mut reading = BTreeSet::new();
    for f in &files {
        let reads = raw_reads(&f.code);
        if reads.is_empty() {
            continue;
        }
        reading.insert(f.rel.as_str());
        if !allowed.contains(f.rel.as_str()) {
            outside.extend(reads.iter().map(|l| format!("src/{}: {l}", f.rel)));
        }
    }
    let stale: Vec<&&str> = allowed.difference(&reading).collect();
    assert!(
        outside.is_empty() && stale.is_empty(),
        "reads of a geometry's TOML table outside its editors (read `Geometry::doc` or the \
         typed fields instead):\n{}\nRAW_DOCUMENT_READERS entries that no longer read it: {stale:?}",
        outside.join("\n")
    );
}
