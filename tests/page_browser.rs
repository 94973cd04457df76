//! The results page in a real browser: headless Chromium (Debian `chromium`) driven by
//! `tests/support/page_check.mjs` through npm's `puppeteer-core`, on the page of a batch (with
//! a loop missing the bar and a clip that cannot be read), on `report --html`, and on a page of
//! 3,000 clips (its load time printed). No console errors, no request but the page's own
//! files, sorting and filtering as the data says, a detail whose preview animates.
//! Screenshots are saved in `target/page-check/` to be looked at.

mod common;

use cyclify::cli::manifest::{MANIFEST_NAME, Manifest};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cyclify-page-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn shots(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("page-check").join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the browser check on a page; fails saying what to install when it cannot run.
fn check_page(page: &Path, shots: &Path, text: &str, light: bool) -> Value {
    let chromium = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&chromium).is_file(),
        "the page test needs Chromium at {chromium} (apt-get install chromium; .ci/run installs it)"
    );
    let root = Command::new("npm").args(["root", "-g"]).output().expect("the page test needs node and npm");
    let module = PathBuf::from(String::from_utf8_lossy(&root.stdout).trim()).join("puppeteer-core");
    assert!(
        module.join("package.json").is_file(),
        "the page test needs puppeteer-core at {} (npm install -g puppeteer-core; .ci/run installs it)",
        module.display()
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/page_check.mjs");
    let run = Command::new("node")
        .arg(&script)
        .arg(page)
        .arg(shots)
        .env("PUPPETEER_MODULE", &module)
        .env("CHROMIUM", &chromium)
        .env("PAGE_TEXT", text)
        .env("PAGE_LIGHT", if light { "1" } else { "0" })
        .output()
        .expect("run node");
    assert!(
        run.status.success(),
        "the browser check failed:\n{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let line = String::from_utf8_lossy(&run.stdout);
    serde_json::from_str(line.trim().lines().last().unwrap_or("")).expect("the check prints JSON")
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect()
}

/// What every page must show, whatever its clips: no errors, nothing fetched but its own
/// files, every row, sorting and filtering as the data says, a detail that animates.
/// `light`: one sort and one verdict filter checked (a large page).
fn check_common(r: &Value, page: &Path, rows: &[(String, String, String)], light: bool) {
    assert_eq!(r["console_errors"], Value::Array(vec![]), "console errors: {r}");
    assert_eq!(r["page_errors"], Value::Array(vec![]), "script errors: {r}");
    assert_eq!(r["failed_requests"], Value::Array(vec![]), "{r}");
    let dir = std::fs::canonicalize(page.parent().unwrap()).unwrap();
    for url in strings(&r["requests"]) {
        let path = url.strip_prefix("file://").unwrap_or_else(|| panic!("a network request: {url}"));
        let path = path.split('#').next().unwrap();
        assert!(Path::new(path).starts_with(&dir), "a request outside the page's folder: {url}");
    }
    assert_eq!(r["rows"].as_u64(), Some(rows.len() as u64), "every clip in the table");
    assert_eq!(r["data_rows"].as_u64(), Some(rows.len() as u64));
    assert!(r["drawn_pictures"].as_u64().unwrap() >= 3, "the first rows' pictures are drawn: {r}");
    // Sorting by name, both ways (the name cell may carry the figures missed below the name).
    let mut names: Vec<String> = rows.iter().map(|(n, _, _)| n.to_lowercase()).collect();
    names.sort();
    let shown: Vec<String> = strings(&r["names_ascending"]).iter().map(|s| s.to_lowercase()).collect();
    for (s, n) in shown.iter().zip(&names) {
        assert!(s.starts_with(n.as_str()), "ascending by name: {shown:?} against {names:?}");
    }
    if !light {
        let down: Vec<String> = strings(&r["names_descending"]).iter().map(|s| s.to_lowercase()).collect();
        for (s, n) in down.iter().zip(names.iter().rev()) {
            assert!(s.starts_with(n.as_str()), "descending by name: {down:?}");
        }
    }
    let steps: Vec<f64> =
        strings(&r["step_descending"]).iter().map(|s| s.parse().unwrap_or(f64::NEG_INFINITY)).collect();
    assert!(steps.windows(2).all(|w| w[0] >= w[1]), "descending by step: {steps:?}");
    assert_eq!(r["sort_state"], "descending");
    // Filtering by verdict: exactly the clips of that verdict.
    for v in if light { &["met"][..] } else { &["met", "missed", "error"][..] } {
        let want = rows.iter().filter(|(_, verdict, _)| verdict == v).count();
        let got = strings(&r[format!("filter_{v}")]);
        assert_eq!(got.len(), want, "filter {v}: {got:?}");
        assert!(got.iter().all(|x| x == v));
    }
    if !light {
        let fails = rows.iter().filter(|(_, v, _)| v != "met").count();
        assert_eq!(strings(&r["filter_fail"]).len(), fails);
        let gait = rows.iter().filter(|(_, _, c)| c == "gait").count();
        assert_eq!(strings(&r["filter_gait"]).len(), gait);
    }
    let q = r["filter_text_query"].as_str().unwrap().to_lowercase();
    let with_text = strings(&r["filter_text"]);
    assert!(!with_text.is_empty(), "the text filter finds {q}");
    assert!(with_text.len() < rows.len(), "the text filter leaves some rows out");
    assert!(with_text.iter().all(|n| n.to_lowercase().contains(&q)), "{with_text:?}");
    assert_eq!(r["after_clear"].as_u64(), Some(rows.len() as u64));
    // The detail: every method's figures (and the raw cut's), the command, the plots, a preview
    // that animates beside the raw cut.
    assert_eq!(r["detail_methods"].as_u64(), Some(9), "{r}");
    assert!(r["detail_command"].as_str().unwrap().starts_with("cyclify loop "));
    assert!(r["detail_reason"].as_str().unwrap().len() > 10);
    assert_eq!(r["detail_plots"].as_u64(), Some(4));
    assert_eq!(r["preview_animates"], true, "the loop's preview changes over time");
    assert_eq!(r["raw_animates"], true, "the raw cut's preview changes over time");
    assert_eq!(r["detail_closed"], true, "Escape closes the detail");
    assert_eq!(r["hash_opens_detail"], true, "#clip=ID opens the detail");
}

fn rows_of(m: &Manifest) -> Vec<(String, String, String)> {
    m.entries
        .values()
        .map(|e| {
            (e.name.clone(), e.verdict().name().to_string(), e.record().map_or("", |r| r.class.name()).to_string())
        })
        .collect()
}

#[test]
fn the_batch_page_works_in_chromium() {
    let clips = common::shared_clips();
    let dir = scratch("batch");
    let lib = dir.join("lib");
    std::fs::create_dir_all(lib.join("walks")).unwrap();
    std::fs::create_dir_all(lib.join("other")).unwrap();
    for f in ["cmu-bvh11/131_01.bvh", "cmu-bvh11/131_03.bvh", "deep-motion-editing/xia_test/angry_13_000.bvh"] {
        let p = clips.join(f);
        std::fs::copy(&p, lib.join("walks").join(p.file_name().unwrap())).unwrap();
    }
    for f in ["fbx/cmu-14_04.fbx", "gltf/cmu-two-actions.glb"] {
        let p = clips.join(f);
        std::fs::copy(&p, lib.join("other").join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(lib.join("other/broken <1>.bvh"), "HIERARCHY\nROOT Hips\n").unwrap();
    let out = dir.join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_cyclify"))
        .args(["batch", lib.to_str().unwrap(), "-o", out.to_str().unwrap(), "--animation", "all", "-q"])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(1), "a clip cannot be read: {}", String::from_utf8_lossy(&run.stdout));
    let manifest = Manifest::load(&out).unwrap();
    assert!(out.join(MANIFEST_NAME).is_file());
    let rows = rows_of(&manifest);
    assert!(rows.iter().any(|(n, _, _)| n.ends_with("#walk_b")), "--animation all: a row per animation");
    let page = out.join("index.html");
    let r = check_page(&page, &shots("batch"), "walks/", false);
    check_common(&r, &page, &rows, false);
    let links = strings(&r["detail_links"]);
    assert_eq!(links.len(), 2, "links to the clip and its loop: {links:?}");
    for l in &links {
        let target = out.join(l.replace("%20", " ").replace("%3C", "<").replace("%3E", ">"));
        assert!(target.is_file(), "the link {l} opens nothing");
    }
    println!("batch page: loaded in {} ms, usable at {} ms", r["load_ms"], r["ready_ms"]);
}

#[test]
fn the_report_page_works_in_chromium() {
    let clips = common::shared_clips();
    let dir = scratch("report");
    let page = dir.join("report.html");
    let run = Command::new(env!("CARGO_BIN_EXE_cyclify"))
        .args(["report", "--html", page.to_str().unwrap()])
        .arg(clips.join("cmu-bvh11"))
        .arg(clips.join("animation-toolkit/cmu-style-loops"))
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(dir.join("report_files").is_dir(), "the details beside the page");
    let data = std::fs::read_to_string(&page).unwrap();
    let start = data.find("id=\"cyclify-data\">").unwrap() + 18;
    let end = start + data[start..].find("</script>").unwrap();
    let v: Value = serde_json::from_str(&data[start..end]).unwrap();
    let rows: Vec<(String, String, String)> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["n"].as_str().unwrap().to_string(),
                r["v"].as_str().unwrap().to_string(),
                r["c"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect();
    assert_eq!(rows.len(), 5);
    let r = check_page(&page, &shots("report"), "LOOP", false);
    check_common(&r, &page, &rows, false);
}

#[test]
fn a_page_of_3000_clips_loads_in_chromium() {
    let clips = common::shared_clips();
    let dir = scratch("big");
    let lib = dir.join("lib");
    std::fs::create_dir_all(&lib).unwrap();
    for f in ["cmu-bvh11/131_01.bvh", "cmu-bvh11/131_03.bvh", "animation-toolkit/cmu-style-loops/AverageWalk_LOOP.bvh"]
    {
        let p = clips.join(f);
        std::fs::copy(&p, lib.join(p.file_name().unwrap())).unwrap();
    }
    let out = dir.join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_cyclify"))
        .args(["batch", lib.to_str().unwrap(), "-o", out.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    assert!(run.status.code().is_some_and(|c| c != 1), "{}", String::from_utf8_lossy(&run.stdout));
    // 3,000 entries: the three real ones under 1,000 names each, their detail files copied.
    let small = Manifest::load(&out).unwrap();
    let mut big = small.clone();
    big.entries.clear();
    let details = out.join("index_files");
    for (k, e) in &small.entries {
        let text = std::fs::read_to_string(details.join(format!("{}.js", e.page_id()))).unwrap();
        for i in 0..1000 {
            let mut c = e.clone();
            c.output = format!("copy{i:04}/{k}");
            c.name = format!("copy{i:04}/{}", e.name);
            std::fs::write(details.join(format!("{}.js", c.page_id())), text.replace(&e.page_id(), &c.page_id()))
                .unwrap();
            big.entries.insert(c.output.clone(), c);
        }
    }
    cyclify::cli::page::write_batch_page(&out, &big).unwrap();
    let page = out.join("index.html");
    let rows = rows_of(&big);
    let r = check_page(&page, &shots("3000"), "copy0001/", true);
    check_common(&r, &page, &rows, true);
    let bytes = std::fs::metadata(&page).unwrap().len();
    println!(
        "3000-clip page ({:.1} MB): usable at {} ms, load event at {} ms, every row in {} ms, a sort shown in full in {} ms \
         (Chromium, headless)",
        bytes as f64 / 1e6,
        r["ready_ms"],
        r["load_ms"],
        r["complete_ms"],
        r["sort_ms"]
    );
}
