//! DeepMimic clips (`{"Loop": ..., "Frames": [[44 floats], ...]}`) on the pybullet
//! `humanoid.urdf` skeleton, found next to the clip.
//!
//! Assumptions (we need plausible joint positions with the right bone lengths, not
//! bit-exact pybullet):
//! - The URDF is modelled at 4x scale; pybullet loads it with `globalScaling = 0.25`, so
//!   joint origins are multiplied by 0.25. Root positions in the clip are already metres.
//! - Joint origins have `rpy = 0` in this URDF, so a joint frame is its parent's frame
//!   translated by the origin; each joint's clip quaternion (w, x, y, z) is its local
//!   rotation in that frame; the root quaternion is global.
//! - Knees and elbows are single-angle hinges about the URDF `<axis>` (z here).
//! - A synthetic `head` point is added 0.175 m above the neck joint (the centre of the
//!   neck link's collision sphere, 0.7 × 0.25), so the canonical layout has a head.
//! - Frame `i`'s first number is the time until frame `i + 1` (the last is often 0). The
//!   pose parameters are resampled (lerp root, slerp quaternions, lerp hinge angles) to a
//!   uniform rate *before* FK, so bone lengths stay exact.

use super::resample::{check_length, locate, output_times, MAX_FRAME_SECONDS};
use super::skeleton::{
    axis_angle, check_parents, fk_frame, mat_to_quat, quat_to_mat, slerp, Mat3, IDENTITY,
};
use super::{Family, IngestError, IngestErrorKind, LoadOptions, Motion, Skeleton};
use std::path::Path;

/// Numbers per frame.
pub const FRAME_WIDTH: usize = 44;

/// URDF scale applied by pybullet.
const URDF_SCALE: f64 = 0.25;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Dof {
    /// Quaternion w, x, y, z at this frame index.
    Spherical(usize),
    /// One angle (radians) at this frame index.
    Hinge(usize),
}

/// Where each joint's parameters sit in a frame (README layout).
const LAYOUT: [(&str, Dof); 12] = [
    ("chest", Dof::Spherical(8)),
    ("neck", Dof::Spherical(12)),
    ("right_hip", Dof::Spherical(16)),
    ("right_knee", Dof::Hinge(20)),
    ("right_ankle", Dof::Spherical(21)),
    ("right_shoulder", Dof::Spherical(25)),
    ("right_elbow", Dof::Hinge(29)),
    ("left_hip", Dof::Spherical(30)),
    ("left_knee", Dof::Hinge(34)),
    ("left_ankle", Dof::Spherical(35)),
    ("left_shoulder", Dof::Spherical(39)),
    ("left_elbow", Dof::Hinge(43)),
];

/// One URDF joint.
#[derive(Clone, Debug)]
struct UrdfJoint {
    name: String,
    parent_link: String,
    child_link: String,
    origin: [f64; 3],
    axis: [f64; 3],
}

/// Value of attribute `name` in the tag text `tag` (tolerates spaces around `=`).
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = tag;
    while let Some(i) = rest.find(name) {
        let before_ok = i == 0 || rest.as_bytes()[i - 1].is_ascii_whitespace();
        let after = rest[i + name.len()..].trim_start();
        if before_ok {
            if let Some(v) = after.strip_prefix('=') {
                let v = v.trim_start();
                let q = v.chars().next()?;
                if q == '"' || q == '\'' {
                    let end = v[1..].find(q)?;
                    return Some(&v[1..1 + end]);
                }
            }
        }
        rest = &rest[i + name.len()..];
    }
    None
}

/// The first `<tag ...>` opening tag's text inside `body`.
fn tag<'a>(body: &'a str, name: &str) -> Option<&'a str> {
    let start = body.find(&format!("<{name}"))?;
    let end = body[start..].find('>')?;
    Some(&body[start..start + end])
}

fn vec3(s: &str) -> Option<[f64; 3]> {
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse().ok())
        .collect::<Option<_>>()?;
    let v: [f64; 3] = v.try_into().ok()?;
    v.iter().all(|x| x.is_finite()).then_some(v)
}

/// Parse the `<joint>` elements of a URDF with a small string scan (the file is simple,
/// machine-written XML; pybullet's copy even ends with a NUL byte that strict XML parsers
/// reject).
fn parse_urdf(path: &Path, text: &str) -> Result<Vec<UrdfJoint>, IngestError> {
    let line_of = |off: usize| text[..off].matches('\n').count() + 1;
    let mut joints = Vec::new();
    let mut from = 0;
    while let Some(i) = text[from..].find("<joint") {
        let start = from + i;
        let Some(len) = text[start..].find("</joint>") else {
            return Err(IngestError::new(
                path,
                Some(line_of(start)),
                IngestErrorKind::TruncatedHeader,
                "<joint> without </joint>".into(),
            ));
        };
        let body = &text[start..start + len];
        from = start + len;
        let bad = |what: &str| {
            IngestError::new(
                path,
                Some(line_of(start)),
                IngestErrorKind::Syntax,
                format!("URDF joint: missing or bad {what}"),
            )
        };
        let open = tag(body, "joint").ok_or_else(|| bad("tag"))?;
        let name = attr(open, "name").ok_or_else(|| bad("name"))?;
        let parent_link = tag(body, "parent").and_then(|t| attr(t, "link"));
        let child_link = tag(body, "child").and_then(|t| attr(t, "link"));
        let origin = match tag(body, "origin").and_then(|t| attr(t, "xyz")) {
            Some(s) => vec3(s).ok_or_else(|| bad("origin xyz"))?,
            None => [0.0; 3],
        };
        let axis = match tag(body, "axis").and_then(|t| attr(t, "xyz")) {
            Some(s) => vec3(s).ok_or_else(|| bad("axis"))?,
            None => [0.0, 0.0, 1.0],
        };
        joints.push(UrdfJoint {
            name: name.to_string(),
            parent_link: parent_link.ok_or_else(|| bad("parent link"))?.to_string(),
            child_link: child_link.ok_or_else(|| bad("child link"))?.to_string(),
            origin,
            axis,
        });
    }
    Ok(joints)
}

/// The humanoid skeleton from the URDF: joint 0 is the `root` link, then every URDF joint
/// below it in file order, then the synthetic `head`. Returns the skeleton (metres) and
/// each joint's hinge axis.
fn build_skeleton(
    path: &Path,
    urdf: &[UrdfJoint],
) -> Result<(Skeleton, Vec<[f64; 3]>), IngestError> {
    let bad = |msg: String| IngestError::new(path, None, IngestErrorKind::BadParents, msg);
    let mut names = vec!["root".to_string()];
    let mut links = vec!["root".to_string()];
    let mut parents = vec![None];
    let mut offsets = vec![[0.0f32; 3]];
    let mut axes = vec![[0.0, 0.0, 1.0]];
    for j in urdf.iter().filter(|j| j.child_link != "root") {
        let parent = links
            .iter()
            .position(|l| *l == j.parent_link)
            .ok_or_else(|| {
                bad(format!(
                    "joint {}: parent link {} not above it",
                    j.name, j.parent_link
                ))
            })?;
        names.push(j.name.clone());
        links.push(j.child_link.clone());
        parents.push(Some(parent));
        let o = j.origin;
        offsets.push([
            (o[0] * URDF_SCALE) as f32,
            (o[1] * URDF_SCALE) as f32,
            (o[2] * URDF_SCALE) as f32,
        ]);
        axes.push(j.axis);
    }
    let neck = names
        .iter()
        .position(|n| n == "neck")
        .ok_or_else(|| bad("URDF has no neck joint".into()))?;
    names.push("head".into());
    parents.push(Some(neck));
    offsets.push([0.0, (0.7 * URDF_SCALE) as f32, 0.0]);
    axes.push([0.0, 0.0, 1.0]);
    check_parents(&parents).map_err(|(_, m)| bad(m))?;
    Ok((
        Skeleton {
            names,
            parents,
            offsets,
        },
        axes,
    ))
}

/// 1-based line where each inner frame array of `"Frames"` starts.
fn frame_lines(text: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let Some(k) = text.find("\"Frames\"") else {
        return out;
    };
    let mut line = text[..k].matches('\n').count() + 1;
    let mut depth = 0;
    for c in text[k..].chars() {
        match c {
            '\n' => line += 1,
            '[' => {
                depth += 1;
                if depth == 2 {
                    out.push(line);
                }
            }
            ']' => {
                depth -= 1;
                if depth == 0 {
                    break;
                }
            }
            _ => {}
        }
    }
    out
}

#[derive(serde::Deserialize)]
struct Clip {
    #[serde(rename = "Frames")]
    frames: Vec<Vec<f64>>,
}

/// Load a DeepMimic clip: finds `humanoid.urdf` next to it, resamples the pose parameters
/// to `opts.fps` (default: 1 / the most common frame duration), then runs FK.
pub fn load(path: &Path, text: &str, opts: &LoadOptions) -> Result<Motion, IngestError> {
    let clip: Clip = serde_json::from_str(text).map_err(|e| {
        let line_text = text.lines().nth(e.line().saturating_sub(1)).unwrap_or("");
        let lower = line_text.to_ascii_lowercase();
        // JSON has no NaN/Infinity; treat such tokens and overflowing numbers as non-finite.
        let non_finite = lower.contains("nan")
            || lower.contains("inf")
            || e.to_string().contains("out of range");
        let kind = if non_finite {
            IngestErrorKind::NonFinite
        } else if e.is_eof() {
            IngestErrorKind::TruncatedMotion
        } else {
            IngestErrorKind::Syntax
        };
        IngestError::new(path, Some(e.line()), kind, format!("JSON: {e}"))
    })?;
    let lines = frame_lines(text);
    let line = |i: usize| lines.get(i).copied();
    if clip.frames.is_empty() {
        return Err(IngestError::new(
            path,
            None,
            IngestErrorKind::Empty,
            "no frames".into(),
        ));
    }
    for (i, f) in clip.frames.iter().enumerate() {
        if f.len() != FRAME_WIDTH {
            return Err(IngestError::new(
                path,
                line(i),
                IngestErrorKind::ChannelCount,
                format!("frame {i} has {} numbers, expected {FRAME_WIDTH}", f.len()),
            ));
        }
        let last = i + 1 == clip.frames.len();
        if f[0] < 0.0 || (f[0] == 0.0 && !last) || f[0] > MAX_FRAME_SECONDS {
            return Err(IngestError::new(
                path,
                line(i),
                IngestErrorKind::FrameTime,
                format!(
                    "frame {i} duration {} s (in (0, {MAX_FRAME_SECONDS}] s; only the last \
                     frame may be 0)",
                    f[0]
                ),
            ));
        }
    }

    let urdf_path = path.with_file_name("humanoid.urdf");
    let urdf_text = std::fs::read(&urdf_path)
        .map_err(|e| IngestError::new(&urdf_path, None, IngestErrorKind::Io, e.to_string()))?;
    let urdf = parse_urdf(&urdf_path, &String::from_utf8_lossy(&urdf_text))?;
    let (skeleton, axes) = build_skeleton(&urdf_path, &urdf)?;
    // Frame offset of each skeleton joint's parameters (None: fixed joint or root).
    let dofs: Vec<Option<Dof>> = skeleton
        .names
        .iter()
        .map(|n| LAYOUT.iter().find(|(name, _)| name == n).map(|(_, d)| *d))
        .collect();
    if let Some((missing, _)) = LAYOUT
        .iter()
        .find(|(n, _)| !skeleton.names.iter().any(|s| s == n))
    {
        return Err(IngestError::new(
            &urdf_path,
            None,
            IngestErrorKind::UnknownSkeleton,
            format!("URDF has no joint {missing}"),
        ));
    }

    // Source times and the target rate.
    let mut times = Vec::with_capacity(clip.frames.len());
    let mut t = 0.0;
    for f in &clip.frames {
        times.push(t);
        t += f[0];
    }
    let fps = match opts.fps {
        Some(fps) => fps as f64,
        None => {
            1.0 / most_common_duration(&clip.frames).ok_or_else(|| {
                IngestError::new(
                    path,
                    line(0),
                    IngestErrorKind::FrameTime,
                    "all durations are 0".into(),
                )
            })?
        }
    };
    check_length(path, times[times.len() - 1], fps)?;
    let out_times = output_times(times[times.len() - 1], fps);

    let nj = skeleton.len();
    let mut positions = Vec::with_capacity(out_times.len() * nj);
    let mut rotations = Vec::with_capacity(out_times.len() * nj);
    let mut root_translation = Vec::with_capacity(out_times.len());
    let mut local_rot: Vec<Mat3> = vec![IDENTITY; nj];
    let mut local_trans: Vec<[f64; 3]> = skeleton
        .offsets
        .iter()
        .map(|o| [o[0] as f64, o[1] as f64, o[2] as f64])
        .collect();
    let mut globals = Vec::with_capacity(nj);
    let mut cursor = 0;
    for t in out_times {
        let (i, a) = locate(&times, t, &mut cursor);
        let (fa, fb) = (
            &clip.frames[i],
            &clip.frames[(i + 1).min(clip.frames.len() - 1)],
        );
        let lerp = |k: usize| fa[k] + (fb[k] - fa[k]) * a as f64;
        let quat = |k: usize| {
            // Normalized in f64: a finite but huge quaternion would overflow f32 first.
            let q = |f: &[f64]| normalize([f[k], f[k + 1], f[k + 2], f[k + 3]]);
            let q = slerp(q(fa), q(fb), a);
            [q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]
        };
        local_trans[0] = [lerp(1), lerp(2), lerp(3)];
        local_rot[0] = quat_to_mat(quat(4));
        for (j, dof) in dofs.iter().enumerate() {
            match dof {
                Some(Dof::Spherical(k)) => local_rot[j] = quat_to_mat(quat(*k)),
                Some(Dof::Hinge(k)) => local_rot[j] = axis_angle(axes[j], lerp(*k)),
                None if j > 0 => local_rot[j] = IDENTITY,
                None => {}
            }
        }
        for r in &local_rot {
            let q = mat_to_quat(r);
            rotations.push([q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]);
        }
        fk_frame(
            &skeleton.parents,
            &local_rot,
            &local_trans,
            &mut globals,
            &mut positions,
        );
        root_translation.push(positions[positions.len() - nj]);
    }
    Ok(Motion {
        source: path.to_path_buf(),
        fps: fps as f32,
        skeleton,
        family: Family::DeepMimic,
        positions,
        rotations: Some(rotations),
        root_translation: Some(root_translation),
        bvh: None,
        joint_map: None,
    })
}

/// `q` scaled to unit length (the identity for a zero quaternion), in f32.
fn normalize(q: [f64; 4]) -> [f32; 4] {
    // Scale by the largest component first so that squaring cannot overflow.
    let m = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if m < 1e-9 || !m.is_finite() {
        return [1.0, 0.0, 0.0, 0.0];
    }
    let q = q.map(|v| v / m);
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|v| (v / n) as f32)
}

/// The most common non-zero frame duration (grouped to 0.1 ms).
fn most_common_duration(frames: &[Vec<f64>]) -> Option<f64> {
    let mut groups: Vec<(i64, usize, f64)> = Vec::new();
    for d in frames.iter().map(|f| f[0]).filter(|d| *d > 0.0) {
        let key = (d * 1e4).round() as i64;
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1 += 1,
            None => groups.push((key, 1, d)),
        }
    }
    groups.iter().max_by_key(|g| g.1).map(|g| g.2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::tests::bone_length_drift;
    use crate::{bundled_data, load_bytes, load_file, test_data};

    #[test]
    fn clips_frame_counts_and_rates() {
        let Some(dir) = test_data("deepmimic-pybullet") else {
            return;
        };
        // README: (clip, frames, frame duration). Roll mixes durations, so it is resampled.
        for (clip, frames, fps) in [
            ("walk", 39, 30.0),
            ("backflip", 29, 16.0),
            ("cartwheel", 164, 60.0),
            ("kick", 47, 30.0),
            ("spin", 107, 24.0),
        ] {
            let m = load_file(
                &dir.join(format!("humanoid3d_{clip}.txt")),
                &LoadOptions::default(),
            )
            .unwrap();
            assert_eq!(m.frames(), frames, "{clip}");
            assert!((m.fps - fps).abs() < 0.05, "{clip}: fps {}", m.fps);
            assert!(bone_length_drift(&m, &[]) < 1e-3, "{clip}");
        }
        let roll = load_file(&dir.join("humanoid3d_roll.txt"), &LoadOptions::default()).unwrap();
        assert!((roll.fps - 60.0).abs() < 0.05);
        assert!(bone_length_drift(&roll, &[]) < 1e-3);
    }

    #[test]
    fn walk_pose_is_plausible() {
        let dir = bundled_data("deepmimic");
        let m = load_file(&dir.join("humanoid3d_walk.txt"), &LoadOptions::default()).unwrap();
        assert_eq!(m.skeleton.len(), 16);
        let idx = |n: &str| m.skeleton.names.iter().position(|x| x == n).unwrap();
        let f = m.frame(0);
        let hips = f[0][1];
        assert!((0.7..1.1).contains(&hips), "root {hips}");
        assert!(f[idx("head")][1] > hips + 0.4);
        let ankle = f[idx("left_ankle")][1].min(f[idx("right_ankle")][1]);
        assert!(ankle < 0.15, "ankle {ankle}");
        // Thigh: 1.686184 * 0.25 m.
        let (h, k) = (f[idx("left_hip")], f[idx("left_knee")]);
        let thigh = ((h[0] - k[0]).powi(2) + (h[1] - k[1]).powi(2) + (h[2] - k[2]).powi(2)).sqrt();
        assert!((thigh - 0.421546).abs() < 1e-4);
    }

    #[test]
    fn broken_clips() {
        let dir = bundled_data("deepmimic");
        let real = std::fs::read_to_string(dir.join("humanoid3d_walk.txt")).unwrap();
        let p = dir.join("humanoid3d_test_in_memory.txt"); // finds the real URDF next to it
        let opts = LoadOptions::default();
        let lines: Vec<&str> = real.lines().collect();
        // Frames start on line 5; line 6 is frame 1.
        let edit = |line: usize, new: &str| {
            let mut l = lines.clone();
            l[line - 1] = new;
            l.join("\n")
        };
        let narrow = lines[5].replacen("0.0415400000,", "", 1);
        let e = load_bytes(&p, edit(6, &narrow).as_bytes(), &opts).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::ChannelCount, Some(6)));
        let negative = lines[5].replacen("0.0333320000", "-0.0333320000", 1);
        let e = load_bytes(&p, edit(6, &negative).as_bytes(), &opts).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::FrameTime, Some(6)));
        // A corrupt duration (found by fuzzing): 3.3e6 s resampled to 30 fps asked for
        // gigabytes and aborted; now the line is named.
        let long = lines[5].replacen("0.0333320000", "3320000", 1);
        let e = load_bytes(&p, edit(6, &long).as_bytes(), &opts).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::FrameTime, Some(6)));
        let nan = lines[5].replacen("0.0415400000", "NaN", 1);
        let e = load_bytes(&p, edit(6, &nan).as_bytes(), &opts).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::NonFinite, Some(6)));
        let huge = lines[5].replacen("0.0415400000", "1e999", 1);
        let e = load_bytes(&p, edit(6, &huge).as_bytes(), &opts).unwrap_err();
        assert_eq!((e.kind, e.line), (IngestErrorKind::NonFinite, Some(6)));
        // A finite root position too large for f32 metres: refused, naming the frame.
        let mut far: Vec<&str> = lines[5].split(',').collect();
        far[1] = "1e300";
        let e = load_bytes(&p, edit(6, &far.join(",")).as_bytes(), &opts).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::NonFinite);
        assert!(e.to_string().contains("frame"), "{e}");
        // A quaternion of any finite length is a rotation: 1e54 times the real one loads
        // as the real one (it was cast to f32 before normalizing, and overflowed).
        let mut long: Vec<String> = lines[5].split(',').map(str::to_string).collect();
        for v in &mut long[4..8] {
            *v = format!("{:e}", v.trim().parse::<f64>().unwrap() * 1e54);
        }
        let scaled = load_bytes(&p, edit(6, &long.join(",")).as_bytes(), &opts).unwrap();
        let plain = load_bytes(&p, real.as_bytes(), &opts).unwrap();
        assert_eq!(scaled.frames(), plain.frames());
        let worst = scaled
            .positions
            .iter()
            .zip(&plain.positions)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "{worst}");
        let cut = lines[..7].join("\n");
        let e = load_bytes(&p, cut.as_bytes(), &opts).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::TruncatedMotion);
        let e = load_bytes(&p, b"{\"Loop\": \"wrap\", \"Frames\": []}", &opts).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::Empty);
    }
}
