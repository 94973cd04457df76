use super::{JointId, ModelError, Skeleton};
use crate::math::{make_sign_continuous, nlerp_short};
use glam::{Quat, Vec3};
use std::sync::Arc;

/// One frame's parent-local pose: a rotation per joint and a translation per translated joint
/// (see [`Skeleton::translated_joints`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalPose {
    pub rotations: Vec<Quat>,
    pub translations: Vec<Vec3>,
}

/// A motion clip: a skeleton and its frames at a fixed frame time.
///
/// # Invariants
/// - at least one frame; `frame_time_secs` is positive and finite;
/// - `rotations` holds `frames * joints` unit quaternions, `[frame][joint]`, each in the same
///   hemisphere as the same joint's on the frame before (sign-continuous);
/// - `translations` holds `frames * translated_joints` finite vectors, `[frame][slot]`.
///
/// A clip never changes once made, so its frames are shared: a clone is cheap (a long take
/// kept beside its analysis is not copied).
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    skeleton: Arc<Skeleton>,
    frame_time_secs: f64,
    frames: usize,
    rotations: Arc<Vec<Quat>>,
    translations: Arc<Vec<Vec3>>,
}

impl Clip {
    /// Checks sizes and values, normalises rotations and makes them sign-continuous.
    pub fn new(
        skeleton: Arc<Skeleton>,
        frame_time_secs: f64,
        mut rotations: Vec<Quat>,
        translations: Vec<Vec3>,
    ) -> Result<Clip, ModelError> {
        if !(frame_time_secs.is_finite() && frame_time_secs > 0.0) {
            return Err(ModelError::BadFrameTime(frame_time_secs));
        }
        let joints = skeleton.len();
        if rotations.is_empty() {
            return Err(ModelError::NoFrames);
        }
        if !rotations.len().is_multiple_of(joints) {
            return Err(ModelError::WrongLength {
                what: "rotations",
                expected: joints * rotations.len().div_ceil(joints),
                got: rotations.len(),
            });
        }
        let frames = rotations.len() / joints;
        let expected = frames * skeleton.translated_joints().len();
        if translations.len() != expected {
            return Err(ModelError::WrongLength { what: "translations", expected, got: translations.len() });
        }
        for (i, q) in rotations.iter_mut().enumerate() {
            let len2 = q.length_squared();
            // Already unit to float precision (the usual case for derived clips): kept as is.
            if (len2 - 1.0).abs() < 1e-5 {
                continue;
            }
            let len = len2.sqrt();
            if !len.is_finite() || len < 1e-6 {
                return Err(ModelError::BadValue {
                    frame: i / joints,
                    joint: skeleton.joint(JointId(i % joints)).name.clone(),
                    what: "rotation",
                });
            }
            *q /= len;
        }
        if let Some(i) = translations.iter().position(|t| !t.is_finite()) {
            let slots = skeleton.translated_joints();
            return Err(ModelError::BadValue {
                frame: i / slots.len(),
                joint: skeleton.joint(slots[i % slots.len()]).name.clone(),
                what: "translation",
            });
        }
        make_sign_continuous(&mut rotations, joints);
        Ok(Clip {
            skeleton,
            frame_time_secs,
            frames,
            rotations: Arc::new(rotations),
            translations: Arc::new(translations),
        })
    }

    /// A clip derived from valid clips by operations that keep rotations unit and every value
    /// finite (interpolation, blending, reflection, reordering): sizes are checked and rotations
    /// made sign-continuous as in [`Clip::new`], but the per-value checks and normalisation are
    /// left to debug builds.
    pub(crate) fn from_unit_parts(
        skeleton: Arc<Skeleton>,
        frame_time_secs: f64,
        rotations: Vec<Quat>,
        translations: Vec<Vec3>,
    ) -> Result<Clip, ModelError> {
        Clip::derived(skeleton, frame_time_secs, rotations, translations, false)
    }

    /// [`Clip::from_unit_parts`] for rotations that are sign-continuous already: those of a
    /// valid clip carried through maps that preserve the angle between quaternions (products
    /// with fixed unit quaternions, sign flips of components, reordering of joints).
    pub(crate) fn from_continuous_unit_parts(
        skeleton: Arc<Skeleton>,
        frame_time_secs: f64,
        rotations: Vec<Quat>,
        translations: Vec<Vec3>,
    ) -> Result<Clip, ModelError> {
        Clip::derived(skeleton, frame_time_secs, rotations, translations, true)
    }

    fn derived(
        skeleton: Arc<Skeleton>,
        frame_time_secs: f64,
        mut rotations: Vec<Quat>,
        translations: Vec<Vec3>,
        continuous: bool,
    ) -> Result<Clip, ModelError> {
        let joints = skeleton.len();
        let frames = rotations.len() / joints.max(1);
        if rotations.is_empty()
            || !rotations.len().is_multiple_of(joints)
            || translations.len() != frames * skeleton.translated_joints().len()
            || !(frame_time_secs.is_finite() && frame_time_secs > 0.0)
        {
            // Clip::new says what is wrong.
            return Clip::new(skeleton, frame_time_secs, rotations, translations);
        }
        debug_assert!(rotations.iter().all(|q| q.is_finite() && (q.length_squared() - 1.0).abs() < 1e-4));
        debug_assert!(translations.iter().all(|t| t.is_finite()));
        if continuous {
            debug_assert!(
                rotations
                    .chunks(joints)
                    .zip(rotations.chunks(joints).skip(1))
                    .all(|(a, b)| a.iter().zip(b).all(|(p, q)| p.dot(*q) >= 0.0))
            );
        } else {
            make_sign_continuous(&mut rotations, joints);
        }
        Ok(Clip {
            skeleton,
            frame_time_secs,
            frames,
            rotations: Arc::new(rotations),
            translations: Arc::new(translations),
        })
    }

    /// Builds a clip from poses, one per frame.
    pub fn from_poses(skeleton: Arc<Skeleton>, frame_time_secs: f64, poses: &[LocalPose]) -> Result<Clip, ModelError> {
        let rotations = poses.iter().flat_map(|p| p.rotations.iter().copied()).collect();
        let translations = poses.iter().flat_map(|p| p.translations.iter().copied()).collect();
        Clip::new(skeleton, frame_time_secs, rotations, translations)
    }

    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The shared skeleton handle, for building derived clips.
    pub fn skeleton_arc(&self) -> &Arc<Skeleton> {
        &self.skeleton
    }

    pub fn frame_count(&self) -> usize {
        self.frames
    }

    pub fn frame_time_secs(&self) -> f64 {
        self.frame_time_secs
    }

    /// `frames * frame_time`: the time a loop of this clip takes.
    pub fn duration_secs(&self) -> f64 {
        self.frames as f64 * self.frame_time_secs
    }

    /// All rotations, `[frame][joint]`.
    pub fn rotations(&self) -> &[Quat] {
        &self.rotations
    }

    /// All stored translations, `[frame][slot]`.
    pub fn translations(&self) -> &[Vec3] {
        &self.translations
    }

    /// The rotations of one frame.
    pub fn frame_rotations(&self, frame: usize) -> &[Quat] {
        let j = self.skeleton.len();
        &self.rotations[frame * j..(frame + 1) * j]
    }

    /// The stored translations of one frame.
    pub fn frame_translations(&self, frame: usize) -> &[Vec3] {
        let n = self.skeleton.translated_joints().len();
        &self.translations[frame * n..(frame + 1) * n]
    }

    /// Parent-local rotation of a joint.
    pub fn rotation(&self, frame: usize, joint: JointId) -> Quat {
        self.rotations[frame * self.skeleton.len() + joint.0]
    }

    /// Parent-local translation of a joint: its position channels where it has them, else its
    /// rest offset.
    pub fn translation(&self, frame: usize, joint: JointId) -> Vec3 {
        match self.skeleton.translation_slot(joint) {
            Some(slot) => self.translations[frame * self.skeleton.translated_joints().len() + slot],
            None => self.skeleton.joint(joint).offset,
        }
    }

    /// One frame as a pose.
    pub fn pose(&self, frame: usize) -> LocalPose {
        LocalPose {
            rotations: self.frame_rotations(frame).to_vec(),
            translations: self.frame_translations(frame).to_vec(),
        }
    }

    /// The pose at fractional frame `f`, interpolated between its two neighbours (clamped to
    /// the clip): nlerp for rotations, lerp for translations.
    pub fn sample(&self, f: f64) -> LocalPose {
        let mut out = LocalPose { rotations: Vec::new(), translations: Vec::new() };
        self.sample_into(f, &mut out);
        out
    }

    /// [`Clip::sample`] into a pose whose buffers are reused.
    pub fn sample_into(&self, f: f64, out: &mut LocalPose) {
        let (i, k, t) = self.frame_pair(f);
        let (ra, rb) = (self.frame_rotations(i), self.frame_rotations(k));
        let (ta, tb) = (self.frame_translations(i), self.frame_translations(k));
        out.rotations.clear();
        out.translations.clear();
        if t <= 0.0 || i == k {
            out.rotations.extend_from_slice(ra);
            out.translations.extend_from_slice(ta);
        } else {
            out.rotations.extend(ra.iter().zip(rb).map(|(a, b)| nlerp_short(*a, *b, t)));
            out.translations.extend(ta.iter().zip(tb).map(|(a, b)| a.lerp(*b, t)));
        }
    }

    /// Where fractional frame `f` falls: the two frames around it (clamped to the clip; equal at
    /// the ends) and the weight on the second, in `[0, 1)`.
    pub fn frame_pair(&self, f: f64) -> (usize, usize, f32) {
        let last = self.frames - 1;
        let f = f.clamp(0.0, last as f64);
        // `f` is not negative, so truncation is the floor.
        let i = (f as usize).min(last);
        let k = (i + 1).min(last);
        (i, k, (f - i as f64) as f32)
    }

    /// Frames `start..end` as a new clip (clamped to the clip; at least one frame).
    pub fn slice(&self, start: usize, end: usize) -> Clip {
        let end = end.min(self.frames).max(1);
        let start = start.min(end - 1);
        let j = self.skeleton.len();
        let n = self.skeleton.translated_joints().len();
        Clip {
            skeleton: self.skeleton.clone(),
            frame_time_secs: self.frame_time_secs,
            frames: end - start,
            rotations: Arc::new(self.rotations[start * j..end * j].to_vec()),
            translations: Arc::new(self.translations[start * n..end * n].to_vec()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Channel, Joint};

    fn skeleton() -> Arc<Skeleton> {
        Arc::new(
            Skeleton::new(vec![
                Joint {
                    name: "Hips".into(),
                    parent: None,
                    offset: Vec3::ZERO,
                    channels: vec![Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation],
                    end_site: None,
                },
                Joint {
                    name: "Leg".into(),
                    parent: Some(JointId(0)),
                    offset: Vec3::new(0.0, -1.0, 0.0),
                    channels: vec![Channel::Xrotation],
                    end_site: Some(Vec3::new(0.0, -1.0, 0.0)),
                },
            ])
            .unwrap(),
        )
    }

    #[test]
    fn constructor_normalises_and_makes_sign_continuous() {
        let q = Quat::from_rotation_x(0.2);
        let clip = Clip::new(skeleton(), 0.1, vec![q * 2.0, q, q, -q], vec![Vec3::ZERO, Vec3::X]).unwrap();
        assert!((clip.rotation(0, JointId(0)).length() - 1.0).abs() < 1e-6);
        assert!(clip.rotation(1, JointId(1)).dot(q) > 0.99);
        assert_eq!(clip.translation(1, JointId(1)), Vec3::new(0.0, -1.0, 0.0));
        assert_eq!(clip.translation(1, JointId(0)), Vec3::X);
    }

    #[test]
    fn constructor_rejects_bad_input() {
        let q = Quat::IDENTITY;
        assert!(matches!(Clip::new(skeleton(), 0.0, vec![q, q], vec![Vec3::ZERO]), Err(ModelError::BadFrameTime(_))));
        assert!(matches!(Clip::new(skeleton(), 0.1, vec![], vec![]), Err(ModelError::NoFrames)));
        assert!(matches!(Clip::new(skeleton(), 0.1, vec![q, q, q], vec![]), Err(ModelError::WrongLength { .. })));
        assert!(matches!(
            Clip::new(skeleton(), 0.1, vec![q, Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)], vec![Vec3::ZERO]),
            Err(ModelError::BadValue { .. })
        ));
        assert!(matches!(Clip::new(skeleton(), 0.1, vec![q, q], vec![Vec3::NAN]), Err(ModelError::BadValue { .. })));
    }

    #[test]
    fn sampling_interpolates_between_frames() {
        let clip = Clip::new(
            skeleton(),
            0.1,
            vec![Quat::IDENTITY, Quat::IDENTITY, Quat::IDENTITY, Quat::from_rotation_x(1.0)],
            vec![Vec3::ZERO, Vec3::X * 2.0],
        )
        .unwrap();
        let p = clip.sample(0.5);
        assert!((p.translations[0].x - 1.0).abs() < 1e-6);
        assert!((crate::math::angle_between(p.rotations[1], Quat::from_rotation_x(0.5))) < 1e-2);
    }
}
