//! The results page: one self-contained HTML file (its script and style inside it, every
//! clip's row and small pictures as data inside it, drawn by the page as rows scroll into
//! view) and beside it a folder of detail files, one script a clip (`FOLDER/ID.js`, which
//! calls `cyclifyDetail(ID, DATA)`), loaded by a `<script>` element when a clip's detail is
//! opened. Nothing is fetched from a network: the page works opened from the file system.

use super::ReportRow;
use super::batch::{ReportExtras, detail_dir};
use super::manifest::{Entry, LoopRecord, MANIFEST_NAME, Manifest, Outcome, PAGE_NAME};
use super::pictures::DetailPictures;
use crate::cyclify::Method;
use crate::io::write_atomic;
use anyhow::Result;
use serde_json::{Value, json};
use std::path::{Component, Path, PathBuf};

const STYLE: &str = include_str!("page/page.css");
const SCRIPT: &str = include_str!("page/page.js");
const TEMPLATE: &str = include_str!("page/page.html");

/// A relative URL of `to` from the folder `from` (both made absolute), each part
/// percent-encoded; a `file://` URL when they share no root.
pub fn relative_href(from: &Path, to: &Path) -> String {
    let abs = |p: &Path| std::fs::canonicalize(p).or_else(|_| std::path::absolute(p)).unwrap_or_else(|_| p.to_owned());
    let (from, to) = (abs(from), abs(to));
    let a: Vec<Component> = from.components().collect();
    let b: Vec<Component> = to.components().collect();
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return format!("file://{}", encode_path(&to));
    }
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_string(), a.len() - common).collect();
    parts.extend(b[common..].iter().map(|c| encode(&c.as_os_str().to_string_lossy())));
    parts.join("/")
}

fn encode_path(p: &Path) -> String {
    p.components()
        .filter(|c| !matches!(c, Component::RootDir))
        .map(|c| encode(&c.as_os_str().to_string_lossy()))
        .fold(String::new(), |acc, s| acc + "/" + &s)
}

/// Percent-encoding of one path part for a URL (as a glTF's relative URIs are written).
fn encode(s: &str) -> String {
    crate::formats::gltf_write::uri_of_file_name(s)
}

/// An output key (`walks/a.loop.bvh`) as a relative URL.
fn key_href(key: &str) -> String {
    key.split('/').map(encode).collect::<Vec<_>>().join("/")
}

fn round(v: f32, digits: i32) -> Value {
    if !v.is_finite() {
        return Value::Null;
    }
    let p = 10f64.powi(digits);
    json!((v as f64 * p).round() / p)
}

fn figures_json(f: &super::manifest::Figures) -> Value {
    let s = f.seam();
    json!({
        "class": f.class.name(),
        "step": round(f.step_ratio, 3),
        "accel": round(f.accel_ratio, 3),
        "jointstep": round(f.max_joint_step_ratio, 3),
        "deviation": round(f.deviation, 3),
        "skate": round(f.foot_skate, 5),
        "skate0": round(f.foot_skate_original, 5),
        "range": round(f.joint_range_ok, 3),
        "delta": round(f.loop_delta_distance, 3),
        "yaw": round(f.loop_delta_yaw_deg, 2),
        "pop": round(f.interior_pop, 3),
        "iaccel": round(f.interior_accel, 3),
        "turn": round(f.turn_error_deg, 2),
        "lateral": f.laterality.map(|v| round(v, 2)),
        "lateral0": f.laterality_original.map(|v| round(v, 2)),
        "posedev": round(f.pose_deviation, 3),
        "bar": s.meets_bar(),
        "fidelity": s.keeps_fidelity(),
        "misses": s.misses(),
    })
}

/// The detail file of one clip: `cyclifyDetail(ID, DATA);`.
pub fn detail_script(id: &str, r: &LoopRecord, extras: &ReportExtras, pictures: Option<&DetailPictures>) -> String {
    let methods: Vec<Value> = r
        .methods
        .iter()
        .map(|(m, f)| match f {
            Ok(f) => json!({"method": m.name(), "figures": figures_json(f)}),
            Err(e) => json!({"method": m.name(), "error": e}),
        })
        .collect();
    let data = json!({
        "methods": methods,
        "before": figures_json(&r.before),
        "category": {"mirror": round(extras.mirror, 4), "reverse": round(extras.reverse, 4)},
        "candidates": extras.candidates,
        "pictures": pictures,
    });
    format!("cyclifyDetail({}, {});\n", json!(id), data)
}

fn row_json(e: &Entry, output_href: Option<String>, input_href: String) -> Value {
    let mut row = json!({
        "id": e.page_id(),
        "n": e.name,
        "i": input_href,
        "v": e.verdict().name(),
        "h": e.hand.is_some(),
    });
    if let Some(o) = output_href {
        row["o"] = json!(o);
    }
    match &e.outcome {
        Outcome::Error { message } => row["e"] = json!(message),
        Outcome::Loop(r) => {
            let f = r.after.seam();
            let ms: String = Method::ALL
                .iter()
                .map(|m| match r.methods.iter().find(|(x, _)| x == m) {
                    Some((_, Ok(f))) if f.seam().meets_bar() => 'y',
                    Some((_, Ok(_))) => 'n',
                    _ => '-',
                })
                .collect();
            row["c"] = json!(r.class.name());
            row["m"] = json!(r.method.name());
            row["r"] = json!(r.reason);
            row["x"] = json!(f.misses());
            row["f"] = json!([
                round(f.step_ratio, 3),
                round(f.accel_ratio, 3),
                round(f.interior_pop, 3),
                round(f.pose_deviation, 3),
                round(f.foot_skate / f.foot_skate_original.max(crate::cyclify::FOOT_SKATE_FLOOR), 3),
                round(f.turn_error_deg, 2),
                round(f.deviation, 3)
            ]);
            row["b"] = json!([round(r.before.step_ratio, 3), round(r.before.accel_ratio, 3)]);
            row["d"] = round((r.frames as f64 * r.frame_time_secs) as f32, 3);
            row["fr"] = json!(r.frames);
            row["fps"] = round((1.0 / r.frame_time_secs) as f32, 3);
            row["cy"] = json!([r.cycle.0, r.cycle.1]);
            row["ms"] = json!(ms);
            row["cmd"] = json!(r.command);
            row["p"] = serde_json::to_value(&r.pictures).unwrap_or(Value::Null);
        }
    }
    row
}

/// The page text: the template with the style, the script and the data put in. Rows are
/// serialised one at a time, so a page of 10,000 clips holds its text and one row at once.
fn page_text(title: &str, detail_folder: &str, header: Value, rows: impl Iterator<Item = Value>) -> Result<String> {
    // Inside a <script> element, "</" must not appear: JSON allows "<\/" for it.
    let safe = |s: String| s.replace("</", "<\\/");
    let head = json!({
        "title": title,
        "details": detail_folder,
        "methods": Method::ALL.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "header": header,
    });
    let mut data = safe(serde_json::to_string(&head)?);
    data.pop(); // the closing brace: the rows follow
    data.push_str(",\"rows\":[");
    for (i, row) in rows.enumerate() {
        if i > 0 {
            data.push(',');
        }
        data.push_str(&safe(serde_json::to_string(&row)?));
    }
    data.push_str("]}");
    let escaped_title = title.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let script = SCRIPT.replace("</", "<\\/");
    let mut out = String::with_capacity(TEMPLATE.len() + STYLE.len() + script.len() + data.len());
    let mut rest = TEMPLATE;
    while let Some(at) = rest.find("{{") {
        out.push_str(&rest[..at]);
        let after = &rest[at + 2..];
        let end = after.find("}}").unwrap_or(after.len());
        match &after[..end] {
            "TITLE" => out.push_str(&escaped_title),
            "STYLE" => out.push_str(STYLE),
            "SCRIPT" => out.push_str(&script),
            "DATA" => out.push_str(&data),
            other => {
                out.push_str("{{");
                out.push_str(other);
                out.push_str("}}");
            }
        }
        rest = after.get(end + 2..).unwrap_or("");
    }
    out.push_str(rest);
    Ok(out)
}

fn folder_name(dir: &Path) -> String {
    dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Writes `OUTDIR/index.html` from the manifest.
pub fn write_batch_page(outdir: &Path, manifest: &Manifest) -> Result<()> {
    let page = outdir.join(PAGE_NAME);
    let rows = manifest.entries.values().map(|e| {
        let output = e.record().map(|_| key_href(&e.output));
        let input = e.inputs.first().map(|i| relative_href(outdir, &i.path)).unwrap_or_default();
        row_json(e, output, input)
    });
    let libraries: Vec<String> = manifest.libraries.iter().map(|l| l.display().to_string()).collect();
    let title = format!("cyclify batch: {}", libraries.join(", "));
    let header = json!({
        "kind": "batch",
        "libraries": libraries,
        "version": manifest.version,
        "manifest": MANIFEST_NAME,
        "settings": manifest.settings,
    });
    let text = page_text(&title, &folder_name(&detail_dir(&page)), header, rows)?;
    write_atomic(&page, text.as_bytes())?;
    Ok(())
}

/// Writes the page of `report --html FILE` (the entries' detail files are in `dir`), and
/// removes detail files of clips no longer reported from `dir`.
pub fn write_report_page(page: &Path, dir: &Path, entries: &[Entry]) -> Result<()> {
    let page_dir =
        page.parent().filter(|p| !p.as_os_str().is_empty()).map(Path::to_owned).unwrap_or(PathBuf::from("."));
    let rows: Vec<Value> = entries
        .iter()
        .map(|e| {
            let input = e
                .inputs
                .first()
                .map(|i| relative_href(&page_dir, &i.path))
                .unwrap_or_else(|| relative_href(&page_dir, Path::new(&e.name)));
            row_json(e, None, input)
        })
        .collect();
    let ids: std::collections::HashSet<String> = entries.iter().map(|e| format!("{}.js", e.page_id())).collect();
    if let Ok(read) = std::fs::read_dir(dir) {
        for f in read.flatten() {
            let name = f.file_name().to_string_lossy().into_owned();
            let ours = name.len() == 19 && name.ends_with(".js") && name[..16].bytes().all(|b| b.is_ascii_hexdigit());
            if ours && !ids.contains(&name) {
                let _ = std::fs::remove_file(f.path());
            }
        }
    }
    let header = json!({"kind": "report", "version": super::manifest::version()});
    let text = page_text("cyclify report", &folder_name(dir), header, rows.into_iter())?;
    write_atomic(page, text.as_bytes())?;
    Ok(())
}

/// The text report's row of a clip measured for the page.
pub fn report_row_of(path: &Path, e: &Entry) -> ReportRow {
    let figures = match &e.outcome {
        Outcome::Error { message } => Err(message.clone()),
        Outcome::Loop(r) => Ok(super::ClipFigures {
            start_secs: r.cycle.0,
            end_secs: r.cycle.1,
            chosen: r.method,
            reason: r.reason.clone(),
            after: r.after.seam(),
            methods: r.methods.iter().map(|(m, f)| (*m, f.as_ref().map(|f| f.seam()).map_err(Clone::clone))).collect(),
        }),
    };
    (path.to_owned(), figures)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hrefs_are_relative_and_encoded() {
        let dir = std::env::temp_dir().join("cyclify-href-test");
        assert_eq!(relative_href(&dir.join("out"), &dir.join("lib/my walk.bvh")), "../lib/my%20walk.bvh");
        assert_eq!(key_href("walks/a b.loop.bvh"), "walks/a%20b.loop.bvh");
    }
}
