mod common;
use cyclify::events::{EventOptions, analyse};
use cyclify::kinematics::forward_kinematics;
use std::io::Write;

#[test]
#[ignore]
fn dump() {
    let rel = std::env::var("CLIP").unwrap();
    let file = cyclify::io::read_clip(&common::shared_clips().join(&rel)).unwrap();
    let clip = &file.clip;
    let poses = forward_kinematics(clip);
    let a = analyse(clip, &poses, &EventOptions::default()).unwrap();
    let b = &a.body;
    let mut out = std::fs::File::create("/tmp/dbg/frames.csv").unwrap();
    writeln!(out, "t,d,lh,rh,lth,rth,lc,rc,lvx,rvx").unwrap();
    let dt = clip.frame_time_secs();
    let (l, r) = (poses.track(b.feet.left), poses.track(b.feet.right));
    let toes = b.toes.map(|(a, c)| (poses.track(a), poses.track(c)));
    for f in 0..clip.frame_count() {
        let (lt, rt) = toes.as_ref().map(|(a, c)| (b.height_of(a[f]), b.height_of(c[f]))).unwrap_or((0.0, 0.0));
        let sp = |t: &[glam::Vec3]| if f > 0 { b.ground(t[f] - t[f - 1]).length() / dt as f32 / b.height } else { 0.0 };
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{}",
            f as f64 * dt,
            a.distance.smooth[f] / b.height,
            b.height_of(l[f]) / b.height,
            b.height_of(r[f]) / b.height,
            lt / b.height,
            rt / b.height,
            a.contacts.left[f] as u8,
            a.contacts.right[f] as u8,
            sp(&l),
            sp(&r)
        )
        .unwrap();
    }
    let mut ev = std::fs::File::create("/tmp/dbg/events.csv").unwrap();
    writeln!(ev, "t,kind,side,max").unwrap();
    for e in &a.events {
        writeln!(ev, "{},{:?},{:?},{}", e.t_secs, e.kind, e.side, e.is_max).unwrap();
    }
    println!("gait {} height {}", a.is_gait, b.height);
}

#[test]
#[ignore]
fn offsets() {
    use cyclify::events::{EventKind, Side, contact_onsets};
    let dir = common::shared_clips();
    let mut out = std::fs::File::create("/tmp/dbg/offsets.csv").unwrap();
    writeln!(out, "clip,side,t,offset").unwrap();
    for rel in common::GAIT_CLIPS {
        let file = cyclify::io::read_clip(&dir.join(rel)).unwrap();
        let clip = &file.clip;
        let dt = clip.frame_time_secs();
        let poses = forward_kinematics(clip);
        let a = analyse(clip, &poses, &EventOptions::default()).unwrap();
        for e in a.events.iter().filter(|e| e.kind == EventKind::Strike) {
            let flags = if e.side == Some(Side::Left) { &a.contacts.left } else { &a.contacts.right };
            let on: Vec<f64> = contact_onsets(flags).into_iter().map(|f| f as f64 * dt).collect();
            let best = on.iter().map(|t| e.t_secs - t).min_by(|x, y| x.abs().total_cmp(&y.abs()));
            writeln!(out, "{},{:?},{},{}", rel, e.side, e.t_secs, best.unwrap_or(f64::NAN)).unwrap();
        }
    }
}

#[test]
#[ignore]
fn gait_all() {
    let dir = common::shared_clips();
    let mut files: Vec<_> = walk(&dir);
    files.sort();
    for p in files {
        let Ok(file) = cyclify::io::read_clip(&p) else { continue };
        let poses = forward_kinematics(&file.clip);
        eprint!("{} :: ", p.strip_prefix(&dir).unwrap().display());
        let a = analyse(&file.clip, &poses, &EventOptions::default());
        eprintln!("  -> gait {:?}", a.map(|a| a.is_gait).ok());
    }
}
fn walk(d: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(d).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            v.extend(walk(&p));
        } else if p.extension().is_some_and(|x| x == "bvh") {
            v.push(p);
        }
    }
    v
}

#[test]
#[ignore]
fn strikes_all() {
    use cyclify::events::EventKind;
    let dir = common::shared_clips();
    let mut files: Vec<_> = walk(&dir);
    files.sort();
    for p in files {
        let Ok(file) = cyclify::io::read_clip(&p) else { continue };
        let poses = forward_kinematics(&file.clip);
        let a = analyse(&file.clip, &poses, &EventOptions::default()).unwrap();
        let n = a.events.iter().filter(|e| e.kind == EventKind::Strike).count();
        if !a.is_gait && n > 0 {
            eprintln!(
                "{}: non-gait with {} strikes, {} cycles",
                p.strip_prefix(&dir).unwrap().display(),
                n,
                a.cycles.len()
            );
        }
    }
}
