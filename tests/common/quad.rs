//! A procedural four-legged animal with exactly known foot strikes: a walk (lateral sequence,
//! each foot on the ground 75% of the stride) and a trot (diagonal pairs together, 60%).
//!
//! The body is horizontal along +Z (the travel direction), +Y up: pelvis, two spine joints to
//! the chest, neck and head in front, a three-joint tail behind; the hind legs hang from the
//! pelvis, the fore legs from the chest (0.7 m ahead), each leg a thigh, a shin, a foot and a
//! toe (the paw touching the ground). The body glides at constant speed, and each leg's ankle
//! follows a path given in the world:
//!
//! - Phase 0 to 0.5 of the leg's cycle (phase 0 is its strike): planted, the paw flat on the
//!   ground.
//! - Phase 0.5 to `stance`: the foot rolls over its toe, which stays planted (the ankle rises
//!   and moves forward): the foot is still on the ground.
//! - Then the swing to the next plant, one stride ahead. The ankle's whole path from phase 0.5
//!   to 1 ends as it began: its last part is the start of the roll's path run backwards and
//!   reflected fore and aft (the foot coming down to its plant as the other one of its pair
//!   rolls off).
//!
//! The two legs of a pair are half a stride apart, so when one strikes the other is at phase
//! 0.5: the distance between their ankles is then largest, and symmetric in time about the
//! strike; its maximum is the strike, exactly. In the walk each fore foot lifts as the hind foot
//! behind it lands. Legs are solved from the
//! ankle by two-bone inverse kinematics in the sagittal plane (hind knees forward, fore knees
//! back). The tail wags once a stride, the head nods twice.

use cyclify::model::{Channel, Clip, Joint, JointId, Skeleton};
use glam::{Quat, Vec3};
use std::f64::consts::{PI, TAU};
use std::sync::Arc;

/// Which gait.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gait {
    /// Lateral sequence: left hind, left fore, right hind, right fore, a quarter stride apart.
    Walk,
    /// Diagonal pairs together: left hind with right fore, right hind with left fore.
    Trot,
}

/// The four legs, in the order of [`Quadruped::phase_offsets`].
pub const LEGS: [&str; 4] = ["LeftHind", "RightHind", "LeftFront", "RightFront"];

pub struct Quadruped {
    pub gait: Gait,
    pub stride_secs: f64,
    pub fps: f64,
    pub frames: usize,
    /// Body speed, m/s (the stride length is `speed * stride_secs`).
    pub speed: f64,
    /// The fraction of the stride each foot is on the ground (flat or rolling over its toe).
    pub stance: f64,
    /// Largest pitch of the foot while it rolls over the toe, radians.
    pub roll: f64,
    /// Height of the hips and shoulders above the ground, m.
    pub hip_height: f64,
}

const THIGH: f64 = 0.28;
const SHIN: f64 = 0.28;
/// The toe's offset from the ankle: down and forward (the ankle stands this high when flat).
const TOE: (f64, f64) = (-0.04, 0.12);
const HIP_X: f32 = 0.1;
const SHOULDER_X: f32 = 0.09;
const CHEST_Z: f64 = 0.7;

/// The joints of the animal as they are added (the root with position channels).
#[derive(Default)]
struct Joints(Vec<Joint>);

impl Joints {
    fn add(&mut self, name: &str, parent: Option<usize>, offset: [f32; 3], end: Option<[f32; 3]>) -> usize {
        let mut channels = if parent.is_none() {
            vec![Channel::Xposition, Channel::Yposition, Channel::Zposition]
        } else {
            Vec::new()
        };
        channels.extend([Channel::Zrotation, Channel::Xrotation, Channel::Yrotation]);
        self.0.push(Joint {
            name: name.to_string(),
            parent: parent.map(JointId),
            offset: Vec3::from(offset),
            channels,
            end_site: end.map(Vec3::from),
        });
        self.0.len() - 1
    }

    /// A leg hanging from `parent` at `x` across: thigh, knee, foot and toe.
    fn leg(&mut self, leg: &str, parent: usize, x: f32) {
        let top = self.add(&format!("{leg}Leg"), Some(parent), [x, 0.0, 0.0], None);
        let knee = self.add(&format!("{leg}Knee"), Some(top), [0.0, -THIGH as f32, 0.0], None);
        let foot = self.add(&format!("{leg}Foot"), Some(knee), [0.0, -SHIN as f32, 0.0], None);
        self.add(&format!("{leg}Toe"), Some(foot), [0.0, TOE.0 as f32, TOE.1 as f32], Some([0.0, 0.0, 0.04]));
    }
}

impl Quadruped {
    pub fn walk() -> Quadruped {
        Quadruped {
            gait: Gait::Walk,
            stride_secs: 1.05,
            fps: 30.0,
            frames: 150,
            speed: 0.6,
            stance: 0.75,
            roll: 0.9,
            hip_height: 0.5,
        }
    }

    pub fn trot() -> Quadruped {
        Quadruped {
            gait: Gait::Trot,
            stride_secs: 0.62,
            fps: 30.0,
            frames: 120,
            speed: 1.3,
            stance: 0.6,
            roll: 0.6,
            hip_height: 0.5,
        }
    }

    /// Each leg's strike as a fraction of the stride after the left hind's.
    pub fn phase_offsets(&self) -> [f64; 4] {
        match self.gait {
            Gait::Walk => [0.0, 0.5, 0.25, 0.75],
            Gait::Trot => [0.0, 0.5, 0.5, 0.0],
        }
    }

    pub fn skeleton(&self) -> Arc<Skeleton> {
        let mut b = Joints::default();
        // Depth first (each joint's subtree contiguous), as a BVH file lists them.
        let hips = b.add("Hips", None, [0.0; 3], None);
        b.leg(LEGS[0], hips, HIP_X);
        b.leg(LEGS[1], hips, -HIP_X);
        let t1 = b.add("Tail1", Some(hips), [0.0, 0.02, -0.12], None);
        let t2 = b.add("Tail2", Some(t1), [0.0, -0.04, -0.15], None);
        b.add("Tail3", Some(t2), [0.0, -0.04, -0.13], Some([0.0, -0.02, -0.1]));
        let spine = b.add("Spine", Some(hips), [0.0, 0.0, 0.35], None);
        let chest = b.add("Chest", Some(spine), [0.0, 0.0, (CHEST_Z - 0.35) as f32], None);
        b.leg(LEGS[2], chest, SHOULDER_X);
        b.leg(LEGS[3], chest, -SHOULDER_X);
        let neck = b.add("Neck", Some(chest), [0.0, 0.12, 0.12], None);
        b.add("Head", Some(neck), [0.0, 0.12, 0.1], Some([0.0, 0.0, 0.18]));
        let joints = b.0;
        Arc::new(Skeleton::new(joints).expect("quadruped skeleton"))
    }

    fn stride(&self) -> f64 {
        self.speed * self.stride_secs
    }

    /// The root's (pelvis's) world position at `t`.
    pub fn root_at(&self, t: f64) -> [f64; 3] {
        [0.0, self.hip_height, self.speed * t]
    }

    /// The ankle's offset from its plant and the foot's pitch while it rolls over its toe, `s`
    /// from 0 (flat) to 1 (toe off).
    fn roll_at(&self, s: f64) -> (f64, f64, f64) {
        let p = self.roll * s;
        // Toe fixed at the plant + TOE; ankle = toe - Rx(p) * TOE.
        let (a, b) = (-TOE.0, TOE.1);
        let (y, z) = (a * p.cos() + b * p.sin() - a, a * p.sin() - b * p.cos() + b);
        (y, z, p)
    }

    /// Ankle offset from the swing's start plant (up, forward) and foot pitch, `u` from 0 (the
    /// foot at phase 0.5) to 1 (its next strike).
    fn swing_at(&self, u: f64) -> (f64, f64, f64) {
        let ur = (self.stance - 0.5) / 0.5;
        // The landing: the start of the roll run backwards, reflected fore and aft (at most a
        // tenth of the stride: what the foot distance about a strike is measured over).
        let wl = ur.min(0.2);
        let length = self.stride();
        let landing = |u: f64| {
            let (y, z, p) = self.roll_at((1.0 - u) / ur);
            (y, length - z, -p)
        };
        if u <= ur {
            return self.roll_at(u / ur);
        }
        if u >= 1.0 - wl {
            return landing(u);
        }
        // Between: a cubic Hermite from the roll's end to the landing's start, with a lift.
        let h = 1e-6;
        let (a, b) = (ur, 1.0 - wl);
        let (y0, z0, p0) = self.roll_at(1.0);
        let (y0h, z0h, _) = self.roll_at(1.0 - h / ur);
        let (y1, z1, p1) = landing(b);
        let (y1h, z1h, _) = landing(b + h);
        let span = b - a;
        let (dy0, dz0) = ((y0 - y0h) / h * span, (z0 - z0h) / h * span);
        let (dy1, dz1) = ((y1h - y1) / h * span, (z1h - z1) / h * span);
        let s = (u - a) / span;
        let (h00, h10, h01, h11) = (
            2.0 * s * s * s - 3.0 * s * s + 1.0,
            s * s * s - 2.0 * s * s + s,
            -2.0 * s * s * s + 3.0 * s * s,
            s * s * s - s * s,
        );
        let y = h00 * y0 + h10 * dy0 + h01 * y1 + h11 * dy1 + 0.05 * (PI * s).sin().powi(2);
        let z = h00 * z0 + h10 * dz0 + h01 * z1 + h11 * dz1;
        let p = p0 + (p1 - p0) * 0.5 * (1.0 - (PI * s).cos());
        (y, z, p)
    }

    /// Leg `leg`'s ankle world position (x left out: the leg's own) and foot pitch at `t`.
    pub fn ankle_at(&self, leg: usize, t: f64) -> (f64, f64, f64) {
        let cycles = t / self.stride_secs - self.phase_offsets()[leg];
        let k = cycles.floor();
        let phase = cycles - k;
        let top_z = if leg < 2 { 0.0 } else { CHEST_Z };
        let strike_t = (k + self.phase_offsets()[leg]) * self.stride_secs;
        let plant = top_z + self.speed * strike_t + 0.25 * self.stride();
        let flat = -TOE.0;
        if phase < 0.5 {
            return (flat, plant, 0.0);
        }
        let (y, z, p) = self.swing_at((phase - 0.5) / 0.5);
        (flat + y, plant + z, p)
    }

    pub fn clip(&self) -> Clip {
        let skeleton = self.skeleton();
        let dt = 1.0 / self.fps;
        let n = skeleton.len();
        let mut rotations = Vec::with_capacity(self.frames * n);
        let mut translations = Vec::with_capacity(self.frames);
        for f in 0..self.frames {
            let t = f as f64 * dt;
            let root = self.root_at(t);
            let mut pose = vec![Quat::IDENTITY; n];
            for (leg, name) in LEGS.iter().enumerate() {
                let (ay, az, pitch) = self.ankle_at(leg, t);
                let top_z = root[2] + if leg < 2 { 0.0 } else { CHEST_Z };
                let (ry, rz) = (ay - root[1], az - top_z);
                let d = (ry * ry + rz * rz).sqrt();
                assert!(d < THIGH + SHIN - 1e-3, "{name} out of reach at {t:.3} s: {d:.3}");
                let dir = -rz.atan2(-ry);
                let b1 = ((THIGH * THIGH + d * d - SHIN * SHIN) / (2.0 * THIGH * d)).acos();
                let b2 = ((SHIN * SHIN + d * d - THIGH * THIGH) / (2.0 * SHIN * d)).acos();
                // Hind knees point forward, fore knees (elbows) back.
                let (thigh, knee) = if leg < 2 { (dir - b1, b1 + b2) } else { (dir + b1, -(b1 + b2)) };
                let id = |suffix: &str| skeleton.find(&format!("{name}{suffix}")).expect("leg joint").0;
                pose[id("Leg")] = Quat::from_rotation_x(thigh as f32);
                pose[id("Knee")] = Quat::from_rotation_x(knee as f32);
                pose[id("Foot")] = Quat::from_rotation_x((pitch - thigh - knee) as f32);
            }
            let x = TAU * t / self.stride_secs;
            let id = |name: &str| skeleton.find(name).expect("joint").0;
            pose[id("Tail1")] = Quat::from_rotation_y(0.25 * x.sin() as f32);
            pose[id("Tail2")] = Quat::from_rotation_y(0.2 * (x - 0.6).sin() as f32);
            pose[id("Neck")] = Quat::from_rotation_x(0.06 * (2.0 * x).sin() as f32);
            rotations.extend(pose);
            translations.push(Vec3::new(root[0] as f32, root[1] as f32, root[2] as f32));
        }
        Clip::new(skeleton, dt, rotations, translations).expect("quadruped clip")
    }

    /// Strike times (s) of leg `leg` inside the clip.
    pub fn strikes_of(&self, leg: usize) -> Vec<f64> {
        let end = (self.frames - 1) as f64 / self.fps;
        (0..).map(|k| (k as f64 + self.phase_offsets()[leg]) * self.stride_secs).take_while(|t| *t <= end).collect()
    }

    /// The hind strikes (s) with the striking side, sorted.
    pub fn hind_strikes(&self) -> Vec<(f64, cyclify::events::Side)> {
        use cyclify::events::Side;
        let mut out: Vec<(f64, Side)> = self.strikes_of(0).into_iter().map(|t| (t, Side::Left)).collect();
        out.extend(self.strikes_of(1).into_iter().map(|t| (t, Side::Right)));
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    /// The fore strikes (s) with the striking side, sorted.
    pub fn fore_strikes(&self) -> Vec<(f64, cyclify::events::Side)> {
        use cyclify::events::Side;
        let mut out: Vec<(f64, Side)> = self.strikes_of(2).into_iter().map(|t| (t, Side::Left)).collect();
        out.extend(self.strikes_of(3).into_iter().map(|t| (t, Side::Right)));
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }
}
