//! `results/report.html` as a reader sees it: rendered by headless Chromium
//! (Debian's `chromium`; .ci/run installs it where it is missing), every
//! figure present, drawn, and inside its box. Screenshots of the page and of
//! one figure at the printed column width are left in
//! `target/chromium-report/` for a person to look at.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::bin;

/// The browser's name on Debian.
const CHROMIUM: &str = "chromium";

fn chromium_present() -> bool {
    Command::new(CHROMIUM)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Runs headless Chromium with `args` on `url`; its stdout, or a panic after
/// two minutes. The output goes through a file: a page's DOM is larger than a
/// pipe holds, and Chromium would wait for a reader that waits for it.
fn chromium(args: &[&str], url: &str) -> String {
    let out_file = tempfile::NamedTempFile::new().unwrap();
    let mut child = Command::new(CHROMIUM)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
        ])
        .args(args)
        .arg(url)
        .stdout(Stdio::from(out_file.reopen().unwrap()))
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("chromium {args:?} did not finish in two minutes");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    String::from_utf8_lossy(&std::fs::read(out_file.path()).unwrap()).into_owned()
}

/// Measures every figure in the page once it is laid out, and writes the
/// measurements as JSON into `<pre id=check>`.
const CHECK_SCRIPT: &str = r#"<pre id=check></pre><script>
const out = [];
document.querySelectorAll('figure').forEach((f, i) => {
  const cap = (f.querySelector('figcaption') || {}).textContent || '';
  const svg = f.querySelector('svg');
  if (!svg) { out.push({i, cap, missing: true}); return; }
  const r = svg.getBoundingClientRect();
  const fr = f.getBoundingClientRect();
  // On screen, so rotated axis labels count as drawn, not as laid out.
  let textOut = [];
  svg.querySelectorAll('text').forEach(t => {
    const b = t.getBoundingClientRect();
    if (b.left < r.left - 1 || b.top < r.top - 1 || b.right > r.right + 1 || b.bottom > r.bottom + 1)
      textOut.push(t.textContent.trim());
  });
  const marks = svg.querySelectorAll('circle,polyline,polygon,path,line').length;
  out.push({i, cap, missing: false, width: r.width, height: r.height, box: fr.width,
            marks, texts: svg.querySelectorAll('text').length, textOut});
});
document.getElementById('check').textContent = JSON.stringify(out);
</script>"#;

fn screenshot_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/chromium-report");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn report_renders_every_figure_inside_its_box() {
    if !chromium_present() {
        eprintln!(
            "SKIPPED: `{CHROMIUM}` is not installed, so report.html was not rendered \
             (install Debian's `chromium` package; .ci/run does where it is missing)"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    bin()
        .args(["reproduce", "--quick", "--quiet", "--seed", "2", "--out"])
        .arg(&out)
        .assert()
        .success();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let checked = html.replace("</body>", &format!("{CHECK_SCRIPT}</body>"));
    let page = out.join("check.html");
    std::fs::write(&page, checked).unwrap();
    let url = format!("file://{}", page.display());
    let dom = chromium(&["--window-size=1280,1000", "--dump-dom"], &url);
    let json = dom
        .split("<pre id=\"check\">")
        .nth(1)
        .and_then(|s| s.split("</pre>").next())
        .unwrap_or_else(|| panic!("the check did not run; the DOM began {:.300}", dom));
    let json = json.replace("&quot;", "\"").replace("&amp;", "&");
    let figures: Vec<serde_json::Value> = serde_json::from_str(&json).unwrap();
    assert_eq!(figures.len(), 10, "figures in the page: {json}");
    for f in &figures {
        let cap = f["cap"].as_str().unwrap();
        assert!(!f["missing"].as_bool().unwrap(), "no SVG in: {cap}");
        let (w, h, bx) = (
            f["width"].as_f64().unwrap(),
            f["height"].as_f64().unwrap(),
            f["box"].as_f64().unwrap(),
        );
        assert!(w > 200.0 && h > 150.0, "{cap}: drawn {w} x {h} px");
        assert!(w <= bx + 1.0, "{cap}: {w} px wide in a {bx} px box");
        assert!(
            f["marks"].as_u64().unwrap() >= 10,
            "{cap}: almost nothing drawn ({f})"
        );
        assert!(
            f["texts"].as_u64().unwrap() >= 5,
            "{cap}: no axes text ({f})"
        );
        assert_eq!(
            f["textOut"].as_array().unwrap().len(),
            0,
            "{cap}: text outside the figure: {f}"
        );
    }
    // For a person: the page, and Figure 11 (one panel wide) at a column.s width.
    let shots = screenshot_dir();
    let page_png = shots.join("report.png");
    chromium(
        &[
            "--window-size=1280,9000",
            &format!("--screenshot={}", page_png.display()),
        ],
        &format!("file://{}", out.join("report.html").display()),
    );
    assert!(std::fs::metadata(&page_png).is_ok_and(|m| m.len() > 10_000));
    // 85 mm at 96 px per inch: a printed column.
    let column = out.join("column.html");
    let svg = std::fs::read_to_string(out.join("figures/fig11_knnr_selection.svg")).unwrap();
    std::fs::write(
        &column,
        format!("<!DOCTYPE html><body style=margin:0><div style=\"width:85mm\">{svg}</div><style>svg{{width:100%;height:auto}}</style>"),
    )
    .unwrap();
    let column_png = shots.join("fig11_at_85mm.png");
    chromium(
        &[
            "--window-size=330,700",
            &format!("--screenshot={}", column_png.display()),
        ],
        &format!("file://{}", column.display()),
    );
    eprintln!(
        "screenshots: {} and {}",
        page_png.display(),
        column_png.display()
    );
}
