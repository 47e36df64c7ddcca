//! A real browser renders `report.html`: headless Chromium (Debian's `chromium`, installed by
//! `.ci/run`) loads a design report of the coarse prototype; every figure must have a non-zero
//! rendered size and there must be no console or load errors; a screenshot is written for a
//! person to look at (the path is printed). Skipped, with a message, where no browser exists.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The browser: `$STIFFACT_BROWSER`, else the first of chromium, chromium-browser,
/// google-chrome on the PATH.
fn browser() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("STIFFACT_BROWSER") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Runs the browser headless with a fresh profile directory; returns (stdout, stderr).
fn run_browser(exe: &Path, profile: &Path, args: &[String]) -> (String, String) {
    let mut cmd = Command::new(exe);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .args(args)
    .stdin(Stdio::null());
    let o = cmd.output().expect("the browser runs");
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Appended to a copy of the report: after load, writes the rendered size of every figure's
/// picture and every error event into a <pre id="probe"> as JSON.
const PROBE: &str = r#"<script>
var errors = [];
window.addEventListener('error', function (e) {
  errors.push(String(e.message || (e.target && (e.target.src || e.target.href)) || 'error'));
}, true);
window.addEventListener('load', function () {
  var sizes = [];
  document.querySelectorAll('figure').forEach(function (f) {
    var pic = f.querySelector('svg, img');
    var r = pic ? pic.getBoundingClientRect() : {width: 0, height: 0};
    var cap = f.querySelector('figcaption');
    sizes.push({w: r.width, h: r.height, caption: cap ? cap.textContent.slice(0, 60) : ''});
  });
  var pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = JSON.stringify({figures: sizes, errors: errors});
  document.body.appendChild(pre);
});
</script>"#;

#[test]
fn report_renders_in_a_headless_browser_with_every_figure_visible() {
    let Some(exe) = browser() else {
        println!(
            "SKIPPED report_renders_in_a_headless_browser: no chromium, chromium-browser or \
             google-chrome on the PATH (set STIFFACT_BROWSER; .ci/run installs Debian's chromium)"
        );
        return;
    };
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("browser");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let geom = super::bundled::coarse_prototype(&dir, "");
    let out = dir.join("report");
    super::util::success(&[
        "design",
        geom.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let n_figures = html.matches("<figure>").count();
    assert!(n_figures >= 16, "only {n_figures} figures in the report");
    let probe = out.join("probe.html");
    std::fs::write(&probe, html.replace("</body>", &format!("{PROBE}</body>"))).unwrap();

    let profile = dir.join("profile-dom");
    std::fs::create_dir_all(&profile).unwrap();
    let (dom, log) = run_browser(
        &exe,
        &profile,
        &[
            "--window-size=1200,900".into(),
            "--dump-dom".into(),
            format!("file://{}", probe.display()),
        ],
    );
    let start = dom
        .find("<pre id=\"probe\">")
        .unwrap_or_else(|| panic!("the probe did not run; browser log:\n{log}"));
    let json = &dom[start + "<pre id=\"probe\">".len()..];
    let json = &json[..json.find("</pre>").unwrap()];
    let json = json
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
        .replace("&lt;", "<")
        .replace("&gt;", ">");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let figures = v["figures"].as_array().unwrap();
    assert_eq!(figures.len(), n_figures, "every figure measured");
    for f in figures {
        let (w, h) = (f["w"].as_f64().unwrap(), f["h"].as_f64().unwrap());
        assert!(
            w > 50.0 && h > 50.0,
            "figure rendered {w} x {h} px: {}",
            f["caption"]
        );
    }
    assert!(
        v["errors"].as_array().unwrap().is_empty(),
        "page errors: {}",
        v["errors"]
    );
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") && (l.contains("ERROR") || l.contains("Uncaught")))
        .collect();
    assert!(
        console_errors.is_empty(),
        "console errors:\n{}",
        console_errors.join("\n")
    );

    let shot = dir.join("report-screenshot.png");
    let profile = dir.join("profile-shot");
    std::fs::create_dir_all(&profile).unwrap();
    let (_, log) = run_browser(
        &exe,
        &profile,
        &[
            "--window-size=1200,2600".into(),
            format!("--screenshot={}", shot.display()),
            format!("file://{}", out.join("report.html").display()),
        ],
    );
    let bytes = std::fs::read(&shot).unwrap_or_else(|_| panic!("no screenshot; log:\n{log}"));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    println!(
        "browser test: {} figures rendered with non-zero size, no errors; screenshot for a person to look at: {}",
        figures.len(),
        shot.display()
    );
}
