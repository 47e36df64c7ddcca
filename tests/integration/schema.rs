//! The one schema from the command line: a misspelt section and a duplicate key in a design
//! file are refused with exit code 2, naming the file, the line and the key (and, for a
//! duplicate, the key to use). Every bundled geometry fits the schema.

use super::util::{root, scratch, stiffact};

fn prototype() -> String {
    std::fs::read_to_string(root().join("geometries/prototype.toml")).unwrap()
}

/// `stiffact design FILE` on `text` written to a scratch file: (exit code, stderr, file path).
fn design_on(name: &str, text: &str) -> (Option<i32>, String, String) {
    let dir = scratch(&format!("schema-{name}"));
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let out = stiffact(&[
        "design",
        path.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        path.display().to_string(),
    )
}

/// 1-based line of the first line of `text` starting with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn a_misspelt_section_is_refused_with_exit_2_naming_file_line_and_section() {
    let text = prototype().replacen("[carriage]", "[carriag]", 1);
    let (code, err, path) = design_on("misspelt.toml", &text);
    assert_eq!(code, Some(2), "{err}");
    let line = line_of(&text, "[carriag]");
    assert!(
        err.contains(&path) && err.contains(&format!("line {line}")) && err.contains("carriag"),
        "{err}"
    );
}

#[test]
fn a_duplicate_key_is_refused_with_exit_2_naming_the_key_to_use() {
    let text = prototype().replacen(
        "clearance_um = 50.0",
        "clearance_um = 50.0\ngap_um = 62.4",
        1,
    );
    let (code, err, path) = design_on("duplicate-gap.toml", &text);
    assert_eq!(code, Some(2), "{err}");
    let line = line_of(&text, "gap_um");
    assert!(
        err.contains(&path)
            && err.contains(&format!("line {line}"))
            && err.contains("contact.gap_um")
            && err.contains("gap.nominal_um"),
        "{err}"
    );
    let text = prototype().replacen(
        "supply_voltage_v = 5.0",
        "supply_voltage_v = 5.0\nturns = 252",
        1,
    );
    let (code, err, _) = design_on("duplicate-turns.toml", &text);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("drive.turns") && err.contains("coil.turns"),
        "{err}"
    );
}

#[test]
fn every_bundled_geometry_fits_the_schema() {
    for entry in std::fs::read_dir(root().join("geometries")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            stiffact::design::input::DesignInput::from_file(&p)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        }
    }
}
