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

/// A figure the check must fault, appended last: two labels drawn over each
/// other and one outside the figure, so an overlap check that cannot see
/// overlaps fails the test instead of passing it.
const CONTROL_FIGURE: &str = r#"<figure><figcaption>control</figcaption>
<svg xmlns="http://www.w3.org/2000/svg" width="300" height="200" viewBox="0 0 300 200">
<text x="20" y="40" font-size="20">overlapping one</text>
<text x="30" y="45" font-size="20">overlapping two</text>
<text x="250" y="190" font-size="20">outside</text></svg></figure>"#;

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
  // Every pair of non-empty text elements whose drawn boxes share more than
  // a pixel each way: labels written over each other.
  const boxes = [...svg.querySelectorAll('text')]
    .filter(t => t.textContent.trim() !== '')
    .map(t => [t.textContent.trim(), t.getBoundingClientRect()]);
  let overlaps = [];
  for (let a = 0; a < boxes.length; a++)
    for (let b = a + 1; b < boxes.length; b++) {
      const [ta, ra] = boxes[a], [tb, rb] = boxes[b];
      const w = Math.min(ra.right, rb.right) - Math.max(ra.left, rb.left);
      const h = Math.min(ra.bottom, rb.bottom) - Math.max(ra.top, rb.top);
      if (w > 1 && h > 1) overlaps.push(ta + ' / ' + tb);
    }
  const marks = svg.querySelectorAll('circle,polyline,polygon,path,line').length;
  out.push({i, cap, missing: false, width: r.width, height: r.height, box: fr.width,
            marks, texts: svg.querySelectorAll('text').length, textOut, overlaps});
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
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    bin()
        .args(["reproduce", "--quick", "--quiet", "--seed", "2"])
        .args(["--hysteresis", "on", "--out"])
        .arg(&out)
        .assert()
        .success();
    // What a reader sees names the hyperparameters as the CLI and the model
    // file do, never as Rust's Debug spells the enums.
    for file in ["report.html", "table1.md", "table1.json", "experiment.json"] {
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        for debug in ["Sigmoid", "Tanh", "Rbf", "Tricube", "Uniform", "\"Distance"] {
            assert!(!text.contains(debug), "{file} spells {debug}");
        }
    }
    if !chromium_present() {
        eprintln!(
            "SKIPPED: `{CHROMIUM}` is not installed, so report.html was not rendered \
             (install Debian's `chromium` package; .ci/run does where it is missing)"
        );
        return;
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let checked = html.replace("</body>", &format!("{CONTROL_FIGURE}{CHECK_SCRIPT}</body>"));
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
    let mut figures: Vec<serde_json::Value> = serde_json::from_str(&json).unwrap();
    let control = figures.pop().unwrap();
    assert_eq!(control["cap"], "control");
    assert_eq!(
        control["overlaps"].as_array().unwrap().len(),
        1,
        "{control}"
    );
    assert_eq!(
        control["textOut"],
        serde_json::json!(["outside"]),
        "{control}"
    );
    // The paper's ten and the hysteresis section's three.
    assert_eq!(figures.len(), 13, "figures in the page: {json}");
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
        assert_eq!(
            f["overlaps"].as_array().unwrap().len(),
            0,
            "{cap}: text over other text: {}",
            f["overlaps"]
        );
    }
    // For a person: the page, and every figure at its printed width.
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
    // One panel is one printed column (85 mm), two panels two columns; at
    // 96 px per inch, drawn at twice the pixels for a sharp picture.
    for entry in std::fs::read_dir(out.join("figures")).unwrap() {
        let path = entry.unwrap().path();
        let svg = std::fs::read_to_string(&path).unwrap();
        let attr = |name: &str| -> f64 {
            svg.split(&format!(" {name}=\""))
                .nth(1)
                .and_then(|w| w.split('"').next())
                .and_then(|w| w.parse().ok())
                .unwrap_or_else(|| panic!("{}: no {name}", path.display()))
        };
        let (width_px, height_px) = (attr("width"), attr("height"));
        let panels = (width_px / f64::from(tendon_ik::report::svg::PANEL_W)).round();
        let column_px = (panels * 85.0 / 25.4 * 96.0).round();
        let page = out.join("column.html");
        std::fs::write(
            &page,
            format!("<!DOCTYPE html><body style=margin:0><div style=\"width:{column_px}px\">{svg}</div><style>svg{{width:100%;height:auto;display:block}}</style>"),
        )
        .unwrap();
        let stem = path.file_stem().unwrap().to_string_lossy();
        let png = shots.join(format!("{stem}_at_{}mm.png", panels * 85.0));
        chromium(
            &[
                &format!(
                    "--window-size={column_px},{}",
                    (column_px * height_px / width_px).ceil()
                ),
                "--force-device-scale-factor=2",
                &format!("--screenshot={}", png.display()),
            ],
            &format!("file://{}", page.display()),
        );
        assert!(
            std::fs::metadata(&png).is_ok_and(|m| m.len() > 5_000),
            "{}",
            png.display()
        );
    }
    eprintln!(
        "screenshots: {} and the figures at print width beside it",
        page_png.display()
    );
}
