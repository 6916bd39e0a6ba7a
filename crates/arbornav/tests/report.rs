//! The HTML report and the scenario SVG, end to end through the `arbornav` binary: a small recorded
//! benchmark, its report opened in headless Chromium (no console errors, the table, every plot and one
//! episode's map and tree in the DOM, a screenshot saved), a folder without recordings, malformed input, and
//! `scenario show S4 --svg` rendered to pixels with resvg.
//!
//! Chromium (Debian package `chromium`) is installed by `.ci/run`; without it the browser checks are skipped
//! locally and fail under CI (`CI` set).

use std::path::{Path, PathBuf};
use std::process::Command;

fn arbornav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_arbornav"))
}

/// Where screenshots and rendered pictures go: `$ARBORNAV_ARTIFACTS` if set, else the target's temp dir.
fn artifacts() -> PathBuf {
    let dir = std::env::var_os("ARBORNAV_ARTIFACTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("report-artifacts"));
    std::fs::create_dir_all(&dir).expect("cannot create the artifacts folder");
    dir
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().expect("cannot run arbornav");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn chromium() -> Option<PathBuf> {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(out) = Command::new("which").arg(name).output()
            && out.status.success()
        {
            let p = String::from_utf8_lossy(&out.stdout).trim().to_string();
            if !p.is_empty() {
                return Some(PathBuf::from(p));
            }
        }
    }
    if std::env::var_os("CI").is_some() {
        panic!("CI: chromium is not installed (.ci/run installs the Debian package)");
    }
    eprintln!("skipping the browser checks: no chromium on PATH (apt-get install -y chromium)");
    None
}

/// Runs headless Chromium on a file: URL; returns (stdout, stderr).
fn headless(browser: &Path, profile: &Path, args: &[&str], url: &str) -> (String, String) {
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-extensions",
            "--allow-file-access-from-files",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=15000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(url)
        .output()
        .expect("cannot run chromium");
    (
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// Console errors and uncaught exceptions in Chromium's log.
fn console_errors(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| {
            (l.contains("CONSOLE") && (l.contains("ERROR") || l.contains("Uncaught")))
                || l.contains("Uncaught")
        })
        .collect()
}

#[test]
fn recorded_run_report_opens_in_chromium_with_table_plots_map_and_tree() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("results");
    let stdout = run_ok(
        arbornav()
            .args(["bench", "--runs", "1", "--record", "--quiet", "--out"])
            .arg(&out),
    );
    assert!(stdout.contains("report: "), "{stdout}");
    let report = out.join("report.html");
    let html = std::fs::read_to_string(&report).unwrap();
    for id in [
        "results-table",
        "plot-success",
        "plot-plan-length",
        "plot-replans",
        "plot-cost-roles",
        "plot-tokens-roles",
        "ep-S1-tree-00",
        "group-S4-tree",
    ] {
        assert!(
            html.contains(&format!("id=\"{id}\"")),
            "no #{id} in the page"
        );
    }
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http") && !html.contains("url(http"),
        "the page must not load anything from the network"
    );
    assert!(!html.contains("no-recordings"));
    // Deterministic: the same folder gives the same page.
    run_ok(arbornav().arg("report").arg(&out));
    assert_eq!(std::fs::read_to_string(&report).unwrap(), html);

    let Some(browser) = chromium() else { return };
    let url = format!("file://{}", report.canonicalize().unwrap().display());
    let profile = tmp.path().join("chromium-profile");
    let (dom, log) = headless(&browser, &profile, &["--dump-dom"], &url);
    let errors = console_errors(&log);
    assert!(errors.is_empty(), "console errors: {errors:#?}");
    assert!(
        dom.contains("data-ready=\"1\""),
        "the page's script did not finish:\n{log}"
    );
    for id in [
        "results-table",
        "plot-success",
        "plot-plan-length",
        "plot-replans",
        "plot-cost-roles",
        "plot-tokens-roles",
    ] {
        assert!(dom.contains(&format!("id=\"{id}\"")), "no #{id} in the DOM");
    }
    // The example episode is unpacked on load: its map and its tree viewer are in the DOM.
    assert!(
        dom.contains("<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"map-"),
        "no episode map in the DOM"
    );
    assert!(
        dom.contains("class=\"treeview\" id=\"tree-"),
        "no tree viewer in the DOM"
    );
    assert!(dom.contains("class=\"tree\""), "no tree drawing in the DOM");
    assert!(dom.contains("id=\"timeline-"), "no timeline in the DOM");

    let art = artifacts();
    for (name, hash) in [
        ("report-top.png", ""),
        ("report-episode.png", "?focus=ep-S4-tree-00"),
    ] {
        let png = art.join(name);
        let _ = std::fs::remove_file(&png);
        let (_, log) = headless(
            &browser,
            &profile,
            &[
                &format!("--screenshot={}", png.display()),
                "--window-size=1400,2200",
                "--hide-scrollbars",
            ],
            &format!("{url}{hash}"),
        );
        let errors = console_errors(&log);
        assert!(errors.is_empty(), "console errors: {errors:#?}");
        let bytes = std::fs::read(&png)
            .unwrap_or_else(|e| panic!("no screenshot {}: {e}\n{log}", png.display()));
        assert!(
            bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000,
            "screenshot too small"
        );
        eprintln!("screenshot: {}", png.display());
    }
}

#[test]
fn a_folder_without_recordings_gets_table_and_plots_and_a_hint() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    run_ok(
        arbornav()
            .args([
                "bench",
                "--runs",
                "1",
                "--scenarios",
                "S1",
                "--methods",
                "tree,step_based",
                "--quiet",
                "--out",
            ])
            .arg(&out),
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"no-recordings\"") && html.contains("--record"));
    assert!(html.contains("id=\"results-table\"") && html.contains("id=\"plot-success\""));
    assert!(!html.contains("class=\"z\""));
    // --no-report writes none.
    let out2 = tmp.path().join("r2");
    run_ok(
        arbornav()
            .args([
                "bench",
                "--runs",
                "1",
                "--scenarios",
                "S1",
                "--methods",
                "tree",
                "--quiet",
                "--no-report",
                "--out",
            ])
            .arg(&out2),
    );
    assert!(!out2.join("report.html").exists());
}

#[test]
fn malformed_input_is_an_error_not_a_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let out = arbornav().arg("report").arg(tmp.path()).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("episodes.jsonl"));
    std::fs::write(tmp.path().join("episodes.jsonl"), "garbage\n{\"x\":1}\n").unwrap();
    let out = arbornav().arg("report").arg(tmp.path()).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("episodes.jsonl:1"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn scenario_svg_renders_to_a_picture_of_the_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let svg_path = tmp.path().join("s4.svg");
    run_ok(
        arbornav()
            .args(["scenario", "show", "S4", "--svg"])
            .arg(&svg_path),
    );
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default()).unwrap();
    let size = tree.size().to_int_size();
    // 12 x 8 m at 60 px/m plus margins and legend.
    assert!(size.width() > 700 && size.height() > 480, "{size:?}");
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let png = artifacts().join("s4.png");
    pixmap.save_png(&png).unwrap();
    // Pixel at a world point (the map's frame: 14 px margin, y up, 60 px per metre).
    let at = |x: f64, y: f64| {
        let px = (14.0 + x * 60.0) as u32;
        let py = (14.0 + (8.0 - y) * 60.0) as u32;
        let p = pixmap.pixel(px, py).unwrap();
        (p.red(), p.green(), p.blue())
    };
    let near = |c: (u8, u8, u8), want: (u8, u8, u8)| {
        (i32::from(c.0) - i32::from(want.0)).abs() < 40
            && (i32::from(c.1) - i32::from(want.1)).abs() < 40
            && (i32::from(c.2) - i32::from(want.2)).abs() < 40
    };
    // The brown box blocking the corridor at (4.2, 4.0), a corner of it away from its label.
    assert!(
        near(at(4.0, 4.2), (0x8c, 0x5e, 0x33)),
        "brown box: {:?}",
        at(4.0, 4.2)
    );
    // The green box at (3.2, 2.2) and the grey barrier at (4.2, 1.0).
    assert!(
        near(at(3.0, 2.0), (0x26, 0xb3, 0x40)),
        "green box: {:?}",
        at(3.0, 2.0)
    );
    assert!(
        near(at(4.2, 1.0), (0x55, 0x55, 0x55)),
        "barrier: {:?}",
        at(4.2, 1.0)
    );
    // Open floor far from everything is white-ish (the field of view tints it a little).
    let floor = at(11.5, 0.5);
    assert!(
        floor.0 > 200 && floor.1 > 200 && floor.2 > 180,
        "floor: {floor:?}"
    );
    eprintln!("rendered: {}", png.display());
}
