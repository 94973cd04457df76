//! Roots for engines (spec section 8): a loop written travelling, in place at the origin, or
//! with root motion on a root joint, and turned with `--face`, on procedural walkers whose
//! travel and turn are known exactly (a straight one and one that turns 96 degrees a stride,
//! with the hips swaying, bobbing and yawing as a capture's do). The written files are read
//! back by cyclify and by plain Python (tests/support/root_forms.py: the readers of
//! scripts/fixtures/readers.py and scripts/check_streams.py, nothing of cyclify's); the seam of
//! an in-place loop is measured on the written output against the travelling loop's; a glTF
//! written back with root motion is the source document with one node added and reparented;
//! a turning capture (Bandai's walk turning left) loops in place as smoothly as it travels.
//! Blender, three.js and Godot 3 play the forms in `scripts/check_engines.sh --root-forms`, a
//! script run by hand (it installs and runs three engines, too slow for CI).

mod common;
#[path = "support/validator.rs"]
mod validator;

use common::Walker;
use cyclify::cyclify::{Facing, Piece, Rig, RootForm, RootMode, Stream, stream};
use cyclify::kinematics::{FootChoice, forward_kinematics};
use cyclify::model::{Clip, Frames, JointId};
use glam::{Quat, Vec3};
use serde_json::Value;
use std::f32::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A walker on a circular arc (a straight line without a turn): the legs of
/// [`common::Walker`], the hips on a base path that starts at `start` heading `heading_deg`
/// (yaw about +Y from +Z) and turns `turn_deg` per stride at a constant rate and speed, and
/// relative to that base path the hips sway sideways (3 cm, once a stride), bob (2 cm, twice
/// a stride) and yaw (6 degrees, once a stride). Every sway has the stride's period, so over
/// whole strides the hips move exactly as the base path does: a turn of `turn_deg` and its
/// chord per stride.
#[derive(Clone, Copy)]
struct ArcWalker {
    turn_deg: f32,
    heading_deg: f32,
    start: Vec3,
}

const PERIOD: f64 = 1.1;
const FPS: f64 = 30.0;
/// Frames in a stride: 33, a whole number, so a stride cut at frame boundaries is exact.
const STRIDE: usize = 33;
const SPEED: f32 = 1.2;
/// The stride looped: frames 33..66.
const CUT: (usize, usize) = (33, 66);

impl ArcWalker {
    fn walker() -> Walker {
        Walker { period_secs: PERIOD, fps: FPS, frames: 150, ..Walker::default() }
    }

    fn omega(&self) -> f32 {
        self.turn_deg.to_radians() / PERIOD as f32
    }

    /// The base path's heading and ground position at time `t`.
    fn base(&self, t: f32) -> (f32, Vec3) {
        let (w, h0) = (self.omega(), self.heading_deg.to_radians());
        let h = h0 + w * t;
        let p = if w.abs() < 1e-9 {
            SPEED * t * Vec3::new(h0.sin(), 0.0, h0.cos())
        } else {
            (SPEED / w) * Vec3::new(h0.cos() - h.cos(), 0.0, h.sin() - h0.sin())
        };
        (h, self.start + p)
    }

    /// The hips' sideways sway, height and yaw sway relative to the base path at time `t`.
    fn sway(t: f32) -> (f32, f32, f32) {
        let x = 2.0 * PI * t / PERIOD as f32;
        (0.03 * x.sin(), 0.95 + 0.02 * (2.0 * x).cos(), 6f32.to_radians() * (x + 0.4).sin())
    }

    /// The hips' position and rotation at time `t`.
    fn hips(&self, t: f32) -> (Vec3, Quat) {
        let (h, p) = self.base(t);
        let (side, height, yaw) = ArcWalker::sway(t);
        let turn = Quat::from_rotation_y(h);
        (p + turn * Vec3::new(side, height, 0.0), Quat::from_rotation_y(h + yaw))
    }

    fn clip(&self) -> Clip {
        let legs = ArcWalker::walker().clip();
        let joints = legs.skeleton().len();
        let mut rotations = legs.rotations().to_vec();
        let mut translations = Vec::new();
        for f in 0..legs.frame_count() {
            let (p, q) = self.hips((f as f64 / FPS) as f32);
            rotations[f * joints] = q;
            translations.push(p);
        }
        Clip::new(legs.skeleton_arc().clone(), 1.0 / FPS, rotations, translations).unwrap()
    }

    /// The ground point under the hips on frame `f` of the clip.
    fn hips_ground(&self, f: usize) -> Vec3 {
        let p = self.hips((f as f64 / FPS) as f32).0;
        Vec3::new(p.x, 0.0, p.z)
    }

    /// The centre of the base path's circle (to the walker's left, `SPEED / omega` away).
    fn centre(&self) -> Vec3 {
        let h0 = self.heading_deg.to_radians();
        self.start + (SPEED / self.omega()) * Vec3::new(h0.cos(), 0.0, -h0.sin())
    }
}

const STRAIGHT: ArcWalker = ArcWalker { turn_deg: 0.0, heading_deg: 0.0, start: Vec3::new(2.0, 0.0, -1.5) };
const TURNING: ArcWalker = ArcWalker { turn_deg: 96.0, heading_deg: 0.0, start: Vec3::new(2.0, 0.0, -1.5) };

/// Heading (radians about +Y from +Z) of a facing direction.
fn yaw_of(v: Vec3) -> f32 {
    v.x.atan2(v.z)
}

/// The heading of the hips from the thighs (left minus right, turned a quarter about up).
fn hip_heading(left: Vec3, right: Vec3) -> f32 {
    let lateral = left - right;
    yaw_of(lateral.cross(Vec3::Y))
}

fn wrap(a: f32) -> f32 {
    cyclify::cyclify::wrap_angle(a)
}

/// `p` turned by `angle` about the vertical through `c`.
fn turned_about(p: Vec3, c: Vec3, angle: f32) -> Vec3 {
    c + Quat::from_rotation_y(angle) * (p - c)
}

fn ground(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

/// The walker's rig and its stride `CUT`, cut at frame boundaries.
fn stride(w: &ArcWalker) -> (Clip, Rig, Piece) {
    let clip = w.clip();
    let rig = Rig::new(&clip, &FootChoice::Auto).unwrap();
    let dt = 1.0 / FPS;
    let piece = Piece::cut(&rig, &clip, CUT.0 as f64 * dt, CUT.1 as f64 * dt).unwrap();
    assert_eq!(piece.clip.frame_count(), STRIDE);
    (clip, rig, piece)
}

/// Joint world positions of every frame, by name.
struct Positions {
    names: Vec<String>,
    frames: Vec<Vec<Vec3>>,
}

impl Positions {
    fn of(frames: &dyn Frames) -> Positions {
        let clip = frames.to_clip().unwrap();
        let poses = forward_kinematics(&clip);
        let names = clip.skeleton().joints().iter().map(|j| j.name.clone()).collect();
        Positions { names, frames: (0..clip.frame_count()).map(|f| poses.frame_positions(f).to_vec()).collect() }
    }

    fn joint(&self, name: &str) -> usize {
        self.names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no joint {name} in {:?}", self.names))
    }

    fn track(&self, name: &str) -> Vec<Vec3> {
        let j = self.joint(name);
        self.frames.iter().map(|f| f[j]).collect()
    }

    fn heading(&self, f: usize) -> f32 {
        hip_heading(self.frames[f][self.joint("LeftUpLeg")], self.frames[f][self.joint("RightUpLeg")])
    }
}

/// The largest second difference of a track at the seams (frames `r * n`, `r` from 1) over the
/// median second difference of the track.
fn seam_ratio(track: &[Vec3], n: usize) -> f32 {
    let second: Vec<f32> =
        (1..track.len() - 1).map(|k| (track[k + 1] - 2.0 * track[k] + track[k - 1]).length()).collect();
    let mut sorted = second.clone();
    sorted.sort_by(f32::total_cmp);
    let median = sorted[sorted.len() / 2].max(1e-9);
    (1..).map(|r| r * n).take_while(|&s| s + 1 < track.len()).map(|s| second[s - 1] / median).fold(0.0, f32::max)
}

#[test]
fn the_steady_part_of_a_loop_delta_is_a_one_parameter_motion() {
    let (_, rig, _) = stride(&TURNING);
    for (yaw, shift) in [(96f32, Vec3::new(0.4, 0.0, 1.1)), (0.0, Vec3::new(0.0, 0.0, 1.3)), (-179.0, Vec3::X)] {
        let d = cyclify::cyclify::GroundTransform { yaw: yaw.to_radians(), shift };
        let close = |a: &cyclify::cyclify::GroundTransform, b: &cyclify::cyclify::GroundTransform| {
            wrap(a.yaw - b.yaw).abs() < 1e-5 && a.shift.distance(b.shift) < 1e-5
        };
        assert!(close(&d.power(&rig, 0.0), &cyclify::cyclify::GroundTransform::IDENTITY));
        assert!(close(&d.power(&rig, 1.0), &d), "{yaw}: {:?} vs {d:?}", d.power(&rig, 1.0));
        for (a, b) in [(0.25, 0.5), (0.3, 0.7), (0.9, 1.1)] {
            let ab = d.power(&rig, a).after(&rig, &d.power(&rig, b));
            assert!(close(&ab, &d.power(&rig, a + b)), "{yaw}: D^{a} D^{b} != D^{}", a + b);
        }
        let back = d.inverse(&rig).after(&rig, &d);
        assert!(close(&back, &cyclify::cyclify::GroundTransform::IDENTITY));
        // Every point moves along a circle about the turn's centre (a line without a turn):
        // equal steps in u are equal turns and equal distances.
        let p = Vec3::new(0.3, 0.0, -0.2);
        let at = |u: f32| {
            let t = d.power(&rig, u);
            rig.yaw_rotation(t.yaw) * p + t.shift
        };
        let steps: Vec<f32> = (0..10).map(|k| at((k + 1) as f32 / 10.0).distance(at(k as f32 / 10.0))).collect();
        assert!(steps.iter().all(|s| (s - steps[0]).abs() < 1e-5), "{yaw}: uneven steps {steps:?}");
    }
}

#[test]
fn each_form_of_a_walkers_stride_moves_and_turns_as_known() {
    const REPS: usize = 3;
    for w in [STRAIGHT, TURNING] {
        let (_, rig, piece) = stride(&w);
        let n = STRIDE;
        let frames = REPS * n + 1;
        let travel = Positions::of(&Stream::new(&rig, &piece, RootMode::Travel, frames).unwrap());
        let in_place = Positions::of(&Stream::new(&rig, &piece, RootMode::InPlace, frames).unwrap());
        let motion = Positions::of(&Stream::new(&rig, &piece, RootMode::Motion, frames).unwrap());
        let height = rig.body.height;
        let tol = 2e-4 * height;
        let g0 = w.hips_ground(CUT.0);
        for f in 0..frames {
            // Travelling, the stride played again and again is the walker walking on: every
            // repetition one turn and one chord further along its arc.
            let (p, _) = w.hips(((CUT.0 + f) as f64 / FPS) as f32);
            let hips = travel.track("Hips")[f];
            assert!(hips.distance(p) < tol, "{}: travel frame {f}: hips at {hips}, the walker at {p}", w.turn_deg);
            // In place, the stride's steady travel and turn are taken out: the hips keep only
            // their sway, about where the first frame stood, which is the origin.
            let k = f % n;
            let t = ((CUT.0 + k) as f64 / FPS) as f32;
            let (side, height_k, yaw) = ArcWalker::sway(t);
            let (side0, _, _) = ArcWalker::sway((CUT.0 as f64 / FPS) as f32);
            let h0 = w.base((CUT.0 as f64 / FPS) as f32).0;
            let want = Quat::from_rotation_y(h0) * Vec3::new(side - side0, height_k, 0.0);
            let got = in_place.track("Hips")[f];
            assert!(got.distance(want) < tol, "{}: in place frame {f}: hips at {got}, expected {want}", w.turn_deg);
            let heading = in_place.heading(f);
            assert!(wrap(heading - h0 - yaw).abs() < 1e-3, "{}: in place frame {f}: heading {heading}", w.turn_deg);
            // Root motion: the root joint starts at the origin and follows the steady arc
            // (the start's ground point turned about the arc's centre at the walk's rate);
            // the body as a whole moves exactly as travelling, moved to start at the origin.
            let u = f as f32 / n as f32;
            let root = motion.track("root")[f];
            let want_root = if w.turn_deg == 0.0 {
                u * SPEED * PERIOD as f32 * Vec3::Z
            } else {
                turned_about(g0, w.centre(), w.turn_deg.to_radians() * u) - g0
            };
            assert!(
                root.distance(want_root) < tol,
                "{}: motion frame {f}: root at {root}, expected {want_root}",
                w.turn_deg
            );
            for (j, name) in travel.names.iter().enumerate() {
                let moved = travel.frames[f][j] - g0;
                let got = motion.frames[f][motion.joint(name)];
                assert!(
                    got.distance(moved) < tol,
                    "{}: motion frame {f}: {name} at {got}, travelling {moved}",
                    w.turn_deg
                );
            }
        }
        // The root joint turns at the walk's steady rate, on every frame.
        let m = Stream::new(&rig, &piece, RootMode::Motion, frames).unwrap();
        assert_eq!(m.skeleton().joint(JointId(0)).name, "root");
        assert_eq!(m.skeleton().joint(JointId(1)).parent, Some(JointId(0)));
        for f in 0..frames {
            let q = m.rotation(f, JointId(0));
            let (axis, angle) = q.to_axis_angle();
            let yaw = if axis.y < 0.0 { -angle } else { angle };
            let want = w.turn_deg.to_radians() * f as f32 / n as f32;
            assert!(wrap(yaw - want).abs() < 1e-4, "{}: root yaw {yaw} on frame {f}, expected {want}", w.turn_deg);
            assert!(axis.y.abs() > 0.999 || angle < 1e-6, "the root turns about up only: {axis}");
            // The hips below it repeat: frame k of every repetition is frame k of the first.
            let k = f % n;
            assert!(m.translation(f, JointId(1)).distance(m.translation(k, JointId(1))) < 1e-6);
            assert!(m.rotation(f, JointId(1)).angle_between(m.rotation(k, JointId(1))) < 1e-6);
        }
    }
}

#[test]
fn facing_turns_the_start_heading_to_the_axis_asked_for() {
    for heading in [90f32, -135.0, 10.0] {
        let w = ArcWalker { heading_deg: heading, ..TURNING };
        let (_, rig, piece) = stride(&w);
        for (face, want) in
            [(Facing::PlusZ, 0f32), (Facing::MinusX, -90.0), (Facing::PlusX, 90.0), (Facing::MinusZ, 180.0)]
        {
            for mode in [RootMode::Travel, RootMode::InPlace, RootMode::Motion] {
                let form = RootForm { mode, face: Some(face) };
                let p = Positions::of(&Stream::new(&rig, &piece, form, STRIDE).unwrap());
                // The hips' own yaw sway on the first frame is all that is left of the heading
                // (the start heading is the hips' heading with the sway averaged out).
                let (_, _, sway) = ArcWalker::sway((CUT.0 as f64 / FPS) as f32);
                let got = p.heading(0) - sway;
                assert!(
                    wrap(got - want.to_radians()).abs() < 1e-3,
                    "heading {heading}, {mode:?} facing {face}: starts at {} degrees",
                    got.to_degrees()
                );
                let hips = p.track("Hips")[0];
                if mode == RootMode::Travel {
                    // Turned about where it stands: the first frame stays where it was.
                    assert!(ground(hips).distance(w.hips_ground(CUT.0)) < 1e-4, "{hips}");
                } else {
                    assert!(ground(hips).length() < 1e-4, "{mode:?}: first frame at {hips}, not the origin");
                }
            }
        }
        // Up is no direction to face.
        let err = Stream::new(&rig, &piece, RootForm { mode: RootMode::InPlace, face: Some(Facing::PlusY) }, STRIDE)
            .err()
            .expect("facing up is refused");
        assert!(err.to_string().contains("+y") && err.to_string().contains("up"), "{err}");
    }
}

#[test]
fn in_place_seams_are_as_smooth_as_travelling_ones_on_walkers() {
    for w in [STRAIGHT, TURNING] {
        let (_, rig, piece) = stride(&w);
        let hips = |mode: RootMode| {
            let clip = stream(&rig, &piece, 3, mode).unwrap();
            let poses = forward_kinematics(&clip);
            poses.track(JointId(0)).to_vec()
        };
        let travel = seam_ratio(&hips(RootMode::Travel), STRIDE);
        let in_place = seam_ratio(&hips(RootMode::InPlace), STRIDE);
        println!(
            "walker turning {} degrees a stride: hips second difference at the seams over the median: travel {travel:.2}, in place {in_place:.2}",
            w.turn_deg
        );
        assert!(in_place <= 1.25 * travel + 0.25, "{}: in place {in_place:.2}, travelling {travel:.2}", w.turn_deg);
    }
}

// ------------------------------------------------------------------ written and read back

fn cyclify(args: &[&dyn AsRef<std::ffi::OsStr>]) -> (String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cyclify")).args(args.iter().map(|a| a.as_ref())).output().unwrap();
    let (stdout, stderr) =
        (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned());
    // 3: written, missing the whole bar (these tests measure the roots, not the bar).
    assert!(matches!(out.status.code(), Some(0) | Some(3)), "cyclify {:?} failed: {stderr}", out.status);
    (stdout, stderr)
}

/// Joint positions of a written file as plain Python reads them, by name.
fn python_positions(file: &Path, names: &[&str]) -> Positions {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/support/root_forms.py");
    let out =
        Command::new("python3").arg(&script).arg(file).args(names).output().unwrap_or_else(|e| {
            panic!("this test reads the written files back with plain Python and needs python3 ({e})")
        });
    assert!(out.status.success(), "root_forms.py {}: {}", file.display(), String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f.as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    Vec3::new(
                        p[0].as_f64().unwrap() as f32,
                        p[1].as_f64().unwrap() as f32,
                        p[2].as_f64().unwrap() as f32,
                    )
                })
                .collect()
        })
        .collect();
    Positions { names: names.iter().map(|n| n.to_string()).collect(), frames }
}

/// Joint positions of a written file as cyclify reads it (its last animation).
fn cyclify_positions(file: &Path) -> Positions {
    let first = cyclify::io::read_clip(file).unwrap();
    let last = first.animations.len().saturating_sub(1);
    let options = cyclify::formats::SceneReadOptions {
        animation: Some(cyclify::formats::AnimationChoice::Index(last)),
        fps: None,
    };
    let file = cyclify::io::read_clip_with(file, &options).unwrap();
    Positions::of(&file.clip)
}

#[test]
fn written_forms_read_back_by_cyclify_and_by_plain_python_move_the_known_deltas() {
    let dir = validator::scratch("root-forms");
    let mut gltfs = Vec::new();
    for (label, w) in [("straight", STRAIGHT), ("turning", TURNING)] {
        let input = dir.join(format!("{label}.bvh"));
        std::fs::write(&input, cyclify::formats::write_bvh(&w.clip())).unwrap();
        let cycle = format!("{}f..{}f", CUT.0, CUT.1);
        let mut seams = Vec::new();
        for ext in ["glb", "bvh"] {
            for (root, face) in [
                ("travel", None),
                ("in-place", None),
                ("motion", None),
                ("in-place", Some("+z")),
                ("motion", Some("-x")),
            ] {
                let out = dir.join(format!("{label}-{root}-{}.{ext}", face.unwrap_or("as-captured")));
                let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![
                    &"loop",
                    &input,
                    &"-o",
                    &out,
                    &"--method",
                    &"raw",
                    &"--cycle",
                    &cycle,
                    &"--repeat",
                    &"3",
                    &"--root",
                    &root,
                ];
                if let Some(f) = &face {
                    args.push(&"--face");
                    args.push(f);
                }
                cyclify(&args);
                if ext == "glb" {
                    gltfs.push(out.clone());
                }
                let names: &[&str] = if root == "motion" {
                    &["root", "Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot"]
                } else {
                    &["Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot"]
                };
                let ours = cyclify_positions(&out);
                let theirs = python_positions(&out, names);
                // glTF ends on the closing key; BVH on the last frame of the last repetition.
                let frames = 3 * STRIDE + (ext == "glb") as usize;
                assert_eq!(theirs.frames.len(), frames, "{}", out.display());
                assert_eq!(ours.frames.len(), frames, "{}", out.display());
                for name in names {
                    for (f, (a, b)) in ours.track(name).iter().zip(theirs.track(name)).enumerate() {
                        assert!(
                            a.distance(b) < 1e-4,
                            "{}: {name} on frame {f}: cyclify reads {a}, Python {b}",
                            out.display()
                        );
                    }
                }
                let hips = theirs.track("Hips");
                let turn_per_loop = w.turn_deg.to_radians();
                let face_yaw = face.map(|f| yaw_of(Facing::parse(f).unwrap().direction()));
                let (_, _, sway0) = ArcWalker::sway((CUT.0 as f64 / FPS) as f32);
                // The heading the first frame starts with (the hips' sway aside).
                let start = face_yaw.unwrap_or(w.base((CUT.0 as f64 / FPS) as f32).0);
                assert!(
                    wrap(theirs.heading(0) - sway0 - start).abs() < 2e-3,
                    "{}: starts heading {}",
                    out.display(),
                    theirs.heading(0)
                );
                for r in 0..3 {
                    for k in 0..STRIDE {
                        let f = r * STRIDE + k;
                        let turned = wrap(theirs.heading(f) - theirs.heading(k) - r as f32 * turn_per_loop);
                        match root {
                            // In place: every repetition the same, at the same place.
                            "in-place" => assert!(hips[f].distance(hips[k]) < 2e-4, "{}: frame {f}", out.display()),
                            // Otherwise each repetition turns one loop's turn further.
                            _ => assert!(turned.abs() < 2e-3, "{}: frame {f} turned {turned} more", out.display()),
                        }
                    }
                }
                match root {
                    "in-place" => {
                        assert!(ground(hips[0]).length() < 1e-4, "{}: starts at {}", out.display(), hips[0]);
                    }
                    "motion" => {
                        // The root joint is on the ground, starts at the origin under the hips
                        // and moves on by exactly the loop's delta each repetition (the walker's
                        // chord and turn); the hips move as travelling, from the origin.
                        let root_track = theirs.track("root");
                        assert!(root_track.iter().all(|p| p.y.abs() < 1e-5), "{}: root off the ground", out.display());
                        assert!(root_track[0].length() < 1e-5 && ground(hips[0]).length() < 1e-4);
                        let chord = if w.turn_deg == 0.0 {
                            SPEED * PERIOD as f32
                        } else {
                            let rho = w.hips_ground(CUT.0).distance(w.centre());
                            2.0 * rho * (0.5 * turn_per_loop).sin()
                        };
                        let step = root_track[STRIDE].length();
                        assert!(
                            (step - chord).abs() < 2e-4,
                            "{}: the root moves {step} a loop, the walker {chord}",
                            out.display()
                        );
                        if ext == "glb" {
                            let last = root_track[3 * STRIDE];
                            let want = if w.turn_deg == 0.0 {
                                3.0 * chord
                            } else {
                                2.0 * w.hips_ground(CUT.0).distance(w.centre()) * (1.5 * turn_per_loop).sin()
                            };
                            assert!(
                                (last.length() - want).abs() < 5e-4,
                                "{}: three loops move the root {}, expected {want}",
                                out.display(),
                                last.length()
                            );
                        }
                    }
                    _ => {}
                }
                if face.is_none() && root != "motion" {
                    seams.push((root, seam_ratio(&hips, STRIDE)));
                }
            }
        }
        for pair in seams.chunks(2) {
            let (travel, in_place) = (pair[0].1, pair[1].1);
            println!(
                "{label}: written hips second difference at the seams over the median: travel {travel:.2}, in place {in_place:.2}"
            );
            assert!(in_place <= 1.25 * travel + 0.25, "{label}: in place {in_place:.2}, travelling {travel:.2}");
        }
    }
    validator::assert_clean(&gltfs);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_figures_printed_for_an_in_place_loop_are_its_own() {
    let dir = validator::scratch("root-figures");
    let input = dir.join("turning.bvh");
    std::fs::write(&input, cyclify::formats::write_bvh(&TURNING.clip())).unwrap();
    let cycle = format!("{}f..{}f", CUT.0, CUT.1);
    let row = |root: &str| -> (f32, f32) {
        let out = dir.join(format!("{root}.bvh"));
        let (stdout, _) =
            cyclify(&[&"loop", &input, &"-o", &out, &"--method", &"raw", &"--cycle", &cycle, &"--root", &root]);
        let line = stdout.lines().find(|l| l.starts_with("raw ")).unwrap_or_else(|| panic!("no raw row in {stdout}"));
        let words: Vec<&str> = line.split_whitespace().collect();
        (words[7].parse().unwrap(), words[8].parse().unwrap())
    };
    let (distance, yaw) = row("travel");
    assert!((yaw - 96.0).abs() < 0.5 && distance > 0.3, "travelling: delta {distance}, yaw {yaw}");
    let (distance, yaw) = row("in-place");
    assert!(distance.abs() < 0.005 && yaw.abs() < 0.05, "in-place: printed delta {distance}, yaw {yaw}");
    let (distance, yaw) = row("motion");
    assert!((yaw - 96.0).abs() < 0.5 && distance > 0.3, "root motion: delta {distance}, yaw {yaw}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ------------------------------------------------------------------ glTF written back

fn glb_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let json = cyclify::formats::split_glb_json(&bytes).unwrap();
    serde_json::from_slice(json).unwrap()
}

/// A source glTF looped with `--root motion` and with `--root travel`: the motion file is the
/// source document with one node added (named `root`, the skeleton's top node's parent in its
/// place), the skins that hold the skeleton holding it too; everything else as the source
/// has it. Played, its joints are where the travelling loop's are, moved to start at the
/// origin, and its root node stays on the ground.
fn check_written_back(source: &Path, dir: &Path, label: &str) -> Vec<(PathBuf, PathBuf)> {
    let motion = dir.join(format!("{label}-motion.glb"));
    let travel = dir.join(format!("{label}-travel.glb"));
    cyclify(&[&"loop", &source, &"-o", &motion, &"--root", &"motion"]);
    cyclify(&[&"loop", &source, &"-o", &travel, &"--root", &"travel"]);
    let src = glb_json(source);
    let out = glb_json(&motion);
    for (key, value) in src.as_object().unwrap() {
        if ["animations", "accessors", "bufferViews", "buffers", "nodes", "skins", "scenes"].contains(&key.as_str()) {
            continue;
        }
        assert_eq!(&out[key], value, "{label}: {key} changed");
    }
    for key in ["accessors", "bufferViews"] {
        let (a, b) = (src[key].as_array().unwrap(), out[key].as_array().unwrap());
        assert!(b.len() > a.len(), "{label}: {key}");
    }
    let (src_nodes, out_nodes) = (src["nodes"].as_array().unwrap(), out["nodes"].as_array().unwrap());
    assert_eq!(out_nodes.len(), src_nodes.len() + 1, "{label}: one node added");
    let new = src_nodes.len();
    let added = &out_nodes[new];
    let top = added["children"][0].as_u64().unwrap() as usize;
    assert_eq!(added["name"], "root", "{label}: {added}");
    assert_eq!(added.as_object().unwrap().len(), 2, "{label}: the added node is the identity at rest: {added}");
    let mut reparented = 0;
    for (i, (a, b)) in src_nodes.iter().zip(out_nodes).enumerate() {
        let had = a["children"].as_array().is_some_and(|c| c.iter().any(|x| x.as_u64() == Some(top as u64)));
        if had {
            let mut a = a.clone();
            for c in a["children"].as_array_mut().unwrap() {
                if c.as_u64() == Some(top as u64) {
                    *c = Value::from(new);
                }
            }
            assert_eq!(&a, b, "{label}: node {i}");
            reparented += 1;
        } else {
            assert_eq!(a, b, "{label}: node {i} changed");
        }
    }
    if reparented == 0 {
        let scenes = src["scenes"].to_string().replace(&format!("[{top}"), &format!("[{new}"));
        assert_eq!(out["scenes"].to_string(), scenes, "{label}: the scene roots");
    } else {
        assert_eq!(out["scenes"], src["scenes"], "{label}: scenes");
    }
    for (i, (a, b)) in
        src["skins"].as_array().into_iter().flatten().zip(out["skins"].as_array().into_iter().flatten()).enumerate()
    {
        let mut joints = a["joints"].as_array().unwrap().clone();
        if joints.iter().any(|j| j.as_u64() == Some(top as u64)) {
            joints.push(Value::from(new));
        }
        assert_eq!(b["joints"].as_array().unwrap(), &joints, "{label}: skin {i} joints");
        if let Some(ibm) = b["inverseBindMatrices"].as_u64() {
            let count = out["accessors"][ibm as usize]["count"].as_u64();
            assert_eq!(count, Some(joints.len() as u64), "{label}: skin {i} inverse bind matrices");
        }
        let skeleton =
            if a["skeleton"].as_u64() == Some(top as u64) { Value::from(new) } else { a["skeleton"].clone() };
        assert_eq!(b["skeleton"], skeleton, "{label}: skin {i} skeleton");
    }
    // Played: the source skeleton's joints move as travelling, from the origin; the root node
    // stays on the ground below the top node's start.
    let names: Vec<String> =
        cyclify::io::read_clip(source).unwrap().clip.skeleton().joints().iter().map(|j| j.name.clone()).collect();
    let mut joint_names: Vec<&str> = names.iter().map(String::as_str).collect();
    let m = python_positions(&motion, &{
        let mut n = joint_names.clone();
        n.push("root");
        n
    });
    joint_names.retain(|n| *n != "root");
    let t = python_positions(&travel, &joint_names);
    assert_eq!(m.frames.len(), t.frames.len(), "{label}");
    let top_name = out_nodes[top]["name"].as_str().unwrap();
    let shift = ground(t.track(top_name)[0]);
    let height = m.frames[0].iter().map(|p| p.y).fold(f32::MIN, f32::max)
        - m.frames[0].iter().map(|p| p.y).fold(f32::MAX, f32::min);
    for f in 0..m.frames.len() {
        for name in &joint_names {
            let (a, b) = (m.track(name)[f], t.track(name)[f] - shift);
            assert!(
                a.distance(b) < 1e-4 * height.max(1.0),
                "{label}: {name} on key {f}: {a} with root motion, {b} travelling"
            );
        }
        let root = m.track("root")[f];
        assert!(root.y.abs() < 1e-4 * height.max(1.0), "{label}: the root node off the ground on key {f}: {root}");
    }
    let ours = cyclify_positions(&motion);
    for name in &joint_names {
        for (f, (a, b)) in ours.track(name).iter().zip(m.track(name)).enumerate() {
            assert!(
                a.distance(b) < 1e-4 * height.max(1.0),
                "{label}: {name} on key {f}: cyclify reads {a}, Python {b}"
            );
        }
    }
    vec![(motion, source.to_path_buf())]
}

#[test]
fn gltf_written_back_with_root_motion_adds_one_node_and_changes_nothing_else() {
    let clips = common::shared_clips();
    let dir = validator::scratch("root-writeback");
    let mut pairs = Vec::new();
    pairs.extend(check_written_back(&clips.join("gltf/khronos-CesiumMan.glb"), &dir, "cesium"));
    for name in ["robot_rigid", "two_skins", "robot_noskin"] {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fixtures/gltf/{name}.glb"));
        pairs.extend(check_written_back(&file, &dir, name));
    }
    validator::assert_clean_beside(&pairs);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_turning_capture_loops_in_place_at_the_origin_as_smoothly_as_it_travels() {
    let clips = common::shared_clips();
    let input = clips.join("bandai-namco/dataset-2/dataset-2_walk-turn-left_feminine_001.bvh");
    let dir = validator::scratch("root-capture");
    let mut ratios = Vec::new();
    for root in ["travel", "in-place", "motion"] {
        let out = dir.join(format!("turn-{root}.glb"));
        let (stdout, _) = cyclify(&[&"loop", &input, &"-o", &out, &"--repeat", &"3", &"--root", &root]);
        let frames = stdout.lines().find_map(|l| l.strip_prefix("result: ")).unwrap_or_default().to_string();
        let p = cyclify_positions(&out);
        let hips = p.track("Hips");
        let n = (hips.len() - 1) / 3;
        let ratio = seam_ratio(&hips, n);
        println!("{root}: {frames}; written hips second difference at the seams over the median {ratio:.2}");
        match root {
            "in-place" => {
                assert!(ground(hips[0]).length() < 1e-3, "in place starts at {}", hips[0]);
                for k in 0..n {
                    assert!(hips[k + n].distance(hips[k]) < 1e-3 && hips[k + 2 * n].distance(hips[k]) < 1e-3);
                }
            }
            "motion" => {
                // Bandai's rig has a reference joint at the ground above the hips: it carries
                // the root motion; no joint is added.
                assert_eq!(p.names[0], "joint_Root", "{:?}", p.names);
                assert!(!p.names.iter().any(|n| n == "root"), "{:?}", p.names);
                let root = p.track("joint_Root");
                assert!(root[0].length() < 1e-3 && root.iter().all(|r| r.y.abs() < 1e-3));
            }
            _ => {}
        }
        ratios.push(ratio);
    }
    assert!(ratios[1] <= 1.25 * ratios[0] + 0.25, "in place {:.2}, travelling {:.2}", ratios[1], ratios[0]);
    let _ = std::fs::remove_dir_all(&dir);
}
