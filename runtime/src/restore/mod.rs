//! Restore: turn a [`PathPlan`] into frames of joint positions.
//!
//! 1. Concatenate the database clips. Each segment is turned about the vertical axis and
//!    shifted on the floor so that it continues from the pose the previous take would
//!    have shown next: the root and heading carry over every jump, nothing teleports.
//! 2. Bridge each jump. With the blob's transition network ([`Transition::Auto`] or
//!    [`Transition::Network`]), the `missing` frames centred on the junction are generated
//!    by the network from the `context` frames on either side (the paper's transition
//!    clip). Where a segment is too short for that window, or with [`Transition::Blend`],
//!    the offset at the junction decays to zero over the next `blend` frames (a one-sided
//!    blend in the spirit of inertialization); a segment shorter than the blend hands what
//!    is left of its offset on to the next junction, so offsets never jump.
//! 3. Keep bone lengths: every frame is re-rooted onto bones whose lengths run from the
//!    start pose's to the end pose's (takes of different performers may be mixed).
//! 4. Retime the natural length to the requested one (linear interpolation in time).
//! 5. Gaussian smoothing (sigma 2, radius 5: the paper's window of 10).
//! 6. Meet the requested start and end poses exactly: their offsets fade out over the
//!    first and last `blend` frames. Without an end pose (prediction) the start offset's
//!    part relative to the root is instead kept for the whole motion, turned with its
//!    heading: the observed pose's own way of standing carries on. The end is met up to a
//!    floor transform (where the motion arrives), or with [`RestoreOptions::place_end`]
//!    where it stands: the whole motion is first bent onto it (`warp.rs`).
//! 7. Foot locking (`feet.rs`): feet that are down and slow are held at one horizontal
//!    position through each contact, the correction blended in and out, legs fixed by
//!    two-bone IK (on by default; [`RestoreOptions::foot_lock`], needs the blob's leg chains).

use crate::arena::{Arena, ArenaPlan};
use crate::blob::{Blob, MAX_JOINTS};
use crate::error::Error;
use crate::pose::align;
use crate::search::plan::PathPlan;
use crate::search::pose_search::check_pose;
use crate::transition::TransitionNet;

pub(crate) mod feet;
pub(crate) mod segments;
pub(crate) mod warp;
use segments::{smoothstep, SegmentWalk};

/// How a jump's transition clip is made (with serde: `"auto"`, `"network"`, `"blend"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transition {
    /// The blob's transition network when it has one, else the blend.
    #[default]
    Auto,
    /// The transition network; an error when the blob has none.
    Network,
    /// The one-sided offset blend (the baseline, and the fallback for short segments).
    Blend,
}

/// Restore parameters; [`Default`] gives the tuned values.
///
/// Serializable; JSON has no infinity, so `serde_json` writes a `knee_rate` of infinity
/// (no limit) as `null`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RestoreOptions {
    /// Frames over which a jump's (and the start/end) offset fades out.
    pub blend: u16,
    /// Gaussian smoothing sigma in frames (0 disables smoothing).
    pub smooth_sigma: f32,
    /// Smoothing kernel radius in frames (at most 16).
    pub smooth_radius: u16,
    /// How jumps are bridged.
    pub transition: Transition,
    /// Foot-contact clean-up: hold planted feet still and fix the legs by two-bone IK
    /// (step 7 above; `runtime/src/restore/feet.rs`). Needs the blob's leg chains; a blob without them
    /// locks nothing.
    pub foot_lock: bool,
    /// A foot is down while its ankle is less than this many metres above the leg's rest
    /// height (the blob's, the 5th percentile of the ankle's height in the database).
    pub contact_height: f32,
    /// A down foot is planted while its ankle moves slower than this (m/s, horizontal);
    /// a contact is a run of down frames with a planted frame in it.
    pub contact_speed: f32,
    /// Frames over which a lock's correction blends in before a contact and out after it.
    pub lock_blend: u16,
    /// A contact whose lock would move the ankle more than this (metres, horizontal) from
    /// where it was animated is left as animated (a deliberate slide or pivot).
    pub lock_radius: f32,
    /// With `foot_lock`, also lock the feet of the rotation restore
    /// ([`RotationRestoreJob`](crate::rotations::RotationRestoreJob)): the same lock on
    /// forward kinematics of its rotations, written back as hip, knee and ankle rotations,
    /// so a character playing them plants its feet. Off by default: the IK turns knees
    /// faster than the data does near some jumps (docs/foot-locking.md).
    pub foot_lock_rotations: bool,
    /// Fastest (rad/s) the lock's IK may turn a knee away from its animated bend; where it
    /// would turn faster, the ankle lags the lock for a few frames instead. Default 2; the
    /// rotation lock turns at most 1 rad/s (the smaller of the two is used). Infinite
    /// turns the limit off; must be above 0.
    pub knee_rate: f32,
    /// Meet the end pose where it stands and the way it faces, not only its posture: the
    /// whole motion is bent towards it (`warp.rs`), each frame turned a little more about
    /// its own root, the root's path walked again with its steps turned, and what is
    /// still missing added as a growing shift. Off by default: the end pose is then met
    /// up to a floor transform, placed where and facing where the motion arrives.
    pub place_end: bool,
}

impl Default for RestoreOptions {
    fn default() -> Self {
        RestoreOptions {
            blend: 10,
            smooth_sigma: 2.0,
            smooth_radius: 5,
            transition: Transition::Auto,
            foot_lock: true,
            contact_height: 0.025,
            contact_speed: 0.5,
            lock_blend: 10,
            lock_radius: 0.2,
            foot_lock_rotations: false,
            knee_rate: feet::KNEE_RATE,
            place_end: false,
        }
    }
}

impl RestoreOptions {
    /// Checks the options against `blob` (both restore jobs take the same options).
    pub(crate) fn check(&self, blob: &Blob) -> Result<(), Error> {
        if !(self.smooth_sigma.is_finite() && self.smooth_sigma >= 0.0) || self.smooth_radius > 16 {
            return Err(Error::BadOption {
                what: "smoothing sigma >= 0, radius <= 16",
            });
        }
        let nonneg = |v: f32| v.is_finite() && v >= 0.0;
        if !(nonneg(self.contact_height) && nonneg(self.contact_speed) && nonneg(self.lock_radius))
        {
            return Err(Error::BadOption {
                what: "contact height, contact speed and lock radius finite and >= 0",
            });
        }
        // +infinity (no limit) passes.
        if self.knee_rate.is_nan() || self.knee_rate <= 0.0 {
            return Err(Error::BadOption {
                what: "knee rate above 0 (infinite for no limit)",
            });
        }
        if self.transition == Transition::Network && blob.transition_net().is_none() {
            return Err(Error::BadOption {
                what: "transition network asked for, but the blob has none",
            });
        }
        Ok(())
    }

    pub(crate) fn lock_params(&self, fps: f32) -> feet::LockParams {
        feet::LockParams {
            height: self.contact_height,
            speed: self.contact_speed,
            blend: self.lock_blend as usize,
            radius: self.lock_radius,
            fps,
            knee_rate: self.knee_rate,
        }
    }
}

/// Turns one path into `frames` poses.
pub struct RestoreJob<'b, 'q, 'o> {
    /// The database.
    pub blob: &'b Blob<'b>,
    /// The path (from completion or prediction).
    pub plan: &'q PathPlan,
    /// The pose the motion must start with (global).
    pub start: &'q [[f32; 3]],
    /// The pose it must end with, up to a floor transform, or as it stands with
    /// [`RestoreOptions::place_end`] (`None` for prediction).
    pub end: Option<&'q [[f32; 3]]>,
    /// Options.
    pub options: RestoreOptions,
    /// `frames * joints` positions, frame-major; `frames = out.len() / joints` (at least 2).
    pub out: &'o mut [[f32; 3]],
}

/// Bone length of joint `j` (to its parent) in `pose`.
fn bone(pose: &[[f32; 3]], j: usize, parent: usize) -> f32 {
    match (pose.get(j), pose.get(parent)) {
        (Some(a), Some(b)) => {
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            libm::sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        }
        _ => 0.0,
    }
}

/// Rebuilds `pose` from its root with the bone directions it has and the given lengths.
fn set_bone_lengths(blob: &Blob, pose: &mut [[f32; 3]], lengths: &[f32]) {
    let mut orig = [[0.0f32; 3]; MAX_JOINTS];
    for (o, p) in orig.iter_mut().zip(pose.iter()) {
        *o = *p;
    }
    for j in 1..pose.len() {
        let Some(p) = blob.parent(j) else { continue };
        let (Some(a), Some(b), Some(np), Some(len)) = (
            orig.get(j),
            orig.get(p),
            pose.get(p).copied(),
            lengths.get(j),
        ) else {
            continue;
        };
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let n = libm::sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        if n < 1e-9 {
            continue;
        }
        let s = len / n;
        if let Some(q) = pose.get_mut(j) {
            *q = [np[0] + d[0] * s, np[1] + d[1] * s, np[2] + d[2] * s];
        }
    }
}

impl RestoreJob<'_, '_, '_> {
    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), Error> {
        check_pose(self.blob, self.start)?;
        if let Some(e) = self.end {
            check_pose(self.blob, e)?;
        }
        let j = self.blob.joints();
        // A validated blob has 1..=MAX_JOINTS joints, so the divisions are defined.
        let whole = self.out.len().checked_rem(j) == Some(0);
        if !whole || self.out.len().checked_div(j).unwrap_or(0) < 2 {
            return Err(Error::OutputTooSmall {
                needed: j.saturating_mul(2),
                given: self.out.len(),
            });
        }
        if self.plan.count == 0 || self.plan.count as usize > self.plan.segments.len() {
            return Err(Error::BadOption {
                what: "path has no segments",
            });
        }
        for s in self.plan.segments() {
            if s.is_empty() || s.last as usize >= self.blob.frames() {
                return Err(Error::BadOption {
                    what: "path segment outside the database",
                });
            }
        }
        self.options.check(self.blob)?;
        Ok(())
    }

    /// The network that bridges jumps under these options, if any.
    fn net(&self) -> Option<&TransitionNet<'_>> {
        segments::bridging_net(self.blob, self.options.transition)
    }

    /// Arena bytes a restore of `natural` frames into `frames` frames needs (with any
    /// [`Transition`]: the network's scratch is counted whenever the blob has a network).
    pub fn arena_bytes(blob: &Blob, natural: usize, frames: usize) -> usize {
        let mut p = ArenaPlan::default();
        p.take::<[f32; 3]>(natural.saturating_mul(blob.joints()));
        p.take::<[f32; 3]>(frames.saturating_mul(blob.joints()));
        if let Some(net) = blob.transition_net() {
            p.take::<[f32; 3]>(net.window_frames().saturating_mul(blob.joints()));
            p.take::<u8>(net.arena_bytes());
        }
        p.bytes()
    }

    /// Writes the frames into `out`.
    pub fn run(self, arena: &mut Arena) -> Result<(), Error> {
        self.validate()?;
        let blob = self.blob;
        let j = blob.joints();
        // `validate` checked 1 <= j and frames >= 2; the index arithmetic below stays within
        // `natural * j` and `frames * j`, which the arena held, so saturation never bites.
        let frames = self.out.len().checked_div(j).unwrap_or(0);
        let natural = self.plan.frames() as usize;
        let clip = arena.take::<[f32; 3]>(natural.saturating_mul(j))?;
        let tmp = arena.take::<[f32; 3]>(frames.saturating_mul(j))?;
        let blend = (self.options.blend as usize).max(1);
        let net = self.net();
        let mut walk = SegmentWalk::new(blob, self.plan, self.start, blend, net);

        // 1 + 2: concatenate with floor transforms, fade each jump's residual.
        let mut pose = [[0.0f32; 3]; MAX_JOINTS];
        let mut k = 0usize;
        for (i, seg) in self.plan.segments().iter().enumerate() {
            let placed = walk.place(i, seg)?;
            for (m, f) in (seg.first..=seg.last).enumerate() {
                blob.pose(f as usize, &mut pose)
                    .ok_or(Error::BadOption { what: "frame" })?;
                for (q, p) in pose.iter().take(j).enumerate() {
                    if let Some(c) = clip.get_mut(at(k, j, q)) {
                        *c = placed.place(*p, q, m);
                    }
                }
                k = k.saturating_add(1);
            }
            walk.advance(seg, &placed)?;
        }

        // 2b: the network's transition clips, junction by junction, in place.
        if let Some(net) = net {
            let win = arena.take::<[f32; 3]>(net.window_frames().saturating_mul(j))?;
            let scratch = arena.take::<u8>(net.arena_bytes())?;
            let (c, m) = (net.context(), net.missing());
            let mut k = 0usize;
            for (i, seg) in self.plan.segments().iter().enumerate() {
                if walk.bridged(i) {
                    // Window [g0 - c, g0 + m + c): the gap starts m/2 frames before the jump.
                    let from = k.saturating_sub(m / 2).saturating_sub(c).saturating_mul(j);
                    let src = clip
                        .get(from..from.saturating_add(win.len()))
                        .ok_or(Error::BadOption { what: "frame" })?;
                    // Zips, not `copy_from_slice`: no length check left to panic.
                    for (d, s) in win.iter_mut().zip(src) {
                        *d = *s;
                    }
                    net.fill(win, j, &mut Arena::new(&mut *scratch))?;
                    let gap = c.saturating_mul(j)..c.saturating_add(m).saturating_mul(j);
                    let dst = from.saturating_add(gap.start)..from.saturating_add(gap.end);
                    if let (Some(d), Some(s)) = (clip.get_mut(dst), win.get(gap)) {
                        for (d, s) in d.iter_mut().zip(s) {
                            *d = *s;
                        }
                    }
                }
                k = k.saturating_add(seg.len() as usize);
            }
        }

        // 3: bone lengths running from the start pose's to the end pose's.
        let mut len_a = [0.0f32; MAX_JOINTS];
        let mut len_b = [0.0f32; MAX_JOINTS];
        let end = self.end.unwrap_or(self.start);
        for q in 1..j {
            if let (Some(p), Some(a), Some(b)) =
                (blob.parent(q), len_a.get_mut(q), len_b.get_mut(q))
            {
                *a = bone(self.start, q, p);
                *b = bone(end, q, p);
            }
        }
        let mut lengths = [0.0f32; MAX_JOINTS];
        let lerp_lengths = |t: f32, out: &mut [f32; MAX_JOINTS]| {
            for ((o, a), b) in out.iter_mut().zip(&len_a).zip(&len_b) {
                *o = a + (b - a) * t;
            }
        };

        // 4: retime into `tmp`.
        let scale = if frames > 1 {
            natural.saturating_sub(1) as f32 / frames.saturating_sub(1) as f32
        } else {
            0.0
        };
        for i in 0..frames {
            let t = i as f32 * scale;
            let a = (libm::floorf(t) as usize).min(natural.saturating_sub(1));
            let b = a.saturating_add(1).min(natural.saturating_sub(1));
            let w = t - a as f32;
            for q in 0..j {
                let (Some(pa), Some(pb), Some(o)) = (
                    clip.get(at(a, j, q)),
                    clip.get(at(b, j, q)),
                    tmp.get_mut(at(i, j, q)),
                ) else {
                    continue;
                };
                *o = [
                    pa[0] + (pb[0] - pa[0]) * w,
                    pa[1] + (pb[1] - pa[1]) * w,
                    pa[2] + (pb[2] - pa[2]) * w,
                ];
            }
        }

        // 5: Gaussian smoothing from `tmp` into `out` (indices clamped at the ends).
        let radius = self.options.smooth_radius as i64;
        let sigma = self.options.smooth_sigma;
        let two_sigma_sq = 2.0 * sigma * sigma;
        let mut kernel = [0.0f32; 33];
        let mut ksum = 0.0;
        for (o, w) in kernel
            .iter_mut()
            .enumerate()
            .take(radius.saturating_mul(2).saturating_add(1) as usize)
        {
            let d = o as f32 - radius as f32;
            // A sigma so small that 2 sigma^2 underflows to 0 is no smoothing, not 0/0.
            *w = if two_sigma_sq > 0.0 {
                libm::expf(-d * d / two_sigma_sq)
            } else if d == 0.0 {
                1.0
            } else {
                0.0
            };
            ksum += *w;
        }
        for i in 0..frames {
            for q in 0..j {
                let mut acc = [0.0f32; 3];
                for o in radius.saturating_neg()..=radius {
                    // `max` then `min`, not `clamp`: clamp's `min <= max` assertion is a
                    // panic path wherever the compiler cannot see that `frames >= 1` here.
                    let src = (i as i64)
                        .saturating_add(o)
                        .max(0)
                        .min((frames as i64).saturating_sub(1))
                        as usize;
                    let w = kernel
                        .get(o.saturating_add(radius) as usize)
                        .copied()
                        .unwrap_or(0.0)
                        / ksum;
                    if let Some(p) = tmp.get(at(src, j, q)) {
                        acc = [acc[0] + p[0] * w, acc[1] + p[1] * w, acc[2] + p[2] * w];
                    }
                }
                if let Some(o) = self.out.get_mut(at(i, j, q)) {
                    *o = acc;
                }
            }
        }

        // 6: exact start and end (the end up to a floor transform, or bent onto it with
        // `place_end`), then bone lengths.
        let fade_len = blend.min(frames / 2).max(1);
        let out = &mut *self.out;
        if self.end.is_none() {
            carry_start_offset(self.start, out, j, frames);
        }
        let last = frames.saturating_sub(1);
        if let (true, Some(e)) = (self.options.place_end, self.end) {
            let arrived = out
                .get(last.saturating_mul(j)..frames.saturating_mul(j))
                .unwrap_or(&[]);
            let root_at = |i: usize| out.get(at(i, j, 0)).copied().unwrap_or([0.0; 3]);
            let arrived_root = arrived.first().copied().unwrap_or([0.0; 3]);
            let bend = warp::EndBend::new(frames, root_at, arrived, e, arrived_root);
            let mut walk = bend.walk();
            for i in 0..frames {
                let frame = out
                    .get_mut(at(i, j, 0)..at(i.saturating_add(1), j, 0))
                    .unwrap_or(&mut []);
                let map = walk.step(i, frame.first().copied().unwrap_or([0.0; 3]));
                for p in frame.iter_mut() {
                    *p = map.apply(*p);
                }
            }
        }
        let start_delta = delta(self.start, out.get(..j).unwrap_or(&[]));
        let end_delta = match self.end {
            Some(e) if self.options.place_end => {
                let arrived = out
                    .get(last.saturating_mul(j)..frames.saturating_mul(j))
                    .unwrap_or(&[]);
                Some(delta(e, arrived))
            }
            Some(e) => {
                let arrived = out
                    .get(last.saturating_mul(j)..frames.saturating_mul(j))
                    .unwrap_or(&[]);
                let t = align(e, arrived);
                let mut placed = [[0.0f32; 3]; MAX_JOINTS];
                for (p, q) in placed.iter_mut().zip(e.iter()) {
                    *p = t.apply(*q);
                }
                Some(delta(placed.get(..j).unwrap_or(&[]), arrived))
            }
            None => None,
        };
        for i in 0..frames {
            let ws = 1.0 - smoothstep(i as f32 / fade_len as f32);
            let we = if end_delta.is_some() {
                1.0 - smoothstep(last.saturating_sub(i) as f32 / fade_len as f32)
            } else {
                0.0
            };
            let frame = out
                .get_mut(at(i, j, 0)..at(i.saturating_add(1), j, 0))
                .unwrap_or(&mut []);
            for (q, p) in frame.iter_mut().enumerate() {
                let s = start_delta.get(q).copied().unwrap_or([0.0; 3]);
                let e = end_delta
                    .as_ref()
                    .and_then(|d| d.get(q).copied())
                    .unwrap_or([0.0; 3]);
                for ((v, s), e) in p.iter_mut().zip(s).zip(e) {
                    *v += s * ws + e * we;
                }
            }
            if i != 0 && i != last {
                lerp_lengths(i as f32 / last as f32, &mut lengths);
                set_bone_lengths(blob, frame, &lengths);
            }
        }

        // 7: foot locking, with the retiming buffer (no longer needed) as scratch.
        if self.options.foot_lock {
            let p = self.options.lock_params(blob.fps());
            feet::lock_feet(blob, out, j, frames, &p, tmp);
        }
        Ok(())
    }
}

/// Index of joint `q` of frame `i` in a frame-major buffer of `j` joints per frame
/// (saturating: an index past every buffer reads as missing, never wraps).
#[inline]
fn at(i: usize, j: usize, q: usize) -> usize {
    i.saturating_mul(j).saturating_add(q)
}

/// Prediction (no end pose): adds `start`'s root-relative difference from frame 0 to every
/// frame, turned by each frame's heading change from frame 0 (the floor alignment of the
/// two poses). An observed pose the database lacks (an arm held higher, a wider stance)
/// so carries on through the future instead of snapping to the database's pose within
/// `blend` frames. The root joint (0) gets nothing here: its offset is the plain fade's.
fn carry_start_offset(start: &[[f32; 3]], out: &mut [[f32; 3]], j: usize, frames: usize) {
    let mut first = [[0.0f32; 3]; MAX_JOINTS];
    for (f, p) in first.iter_mut().zip(out.iter().take(j)) {
        *f = *p;
    }
    let first = first.get(..j).unwrap_or(&[]);
    let (Some(s0), Some(f0)) = (start.first(), first.first()) else {
        return;
    };
    let mut local = [[0.0f32; 3]; MAX_JOINTS];
    for ((l, s), f) in local.iter_mut().zip(start).zip(first).skip(1) {
        *l = [
            (s[0] - s0[0]) - (f[0] - f0[0]),
            (s[1] - s0[1]) - (f[1] - f0[1]),
            (s[2] - s0[2]) - (f[2] - f0[2]),
        ];
    }
    for i in 0..frames {
        let frame = out
            .get_mut(at(i, j, 0)..at(i.saturating_add(1), j, 0))
            .unwrap_or(&mut []);
        let yaw = align(first, frame).yaw;
        for (p, l) in frame.iter_mut().zip(&local).skip(1) {
            let d = yaw.apply(*l);
            *p = [p[0] + d[0], p[1] + d[1], p[2] + d[2]];
        }
    }
}

/// `target - from`, joint by joint.
fn delta(target: &[[f32; 3]], from: &[[f32; 3]]) -> [[f32; 3]; MAX_JOINTS] {
    let mut d = [[0.0f32; 3]; MAX_JOINTS];
    for ((o, t), f) in d.iter_mut().zip(target).zip(from) {
        *o = [t[0] - f[0], t[1] - f[1], t[2] - f[2]];
    }
    d
}
