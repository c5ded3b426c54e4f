//! BVH (Biovision hierarchy) parsing and forward kinematics.
//!
//! Every joint has its own channel list and order. A joint's local rotation is the product
//! of its axis rotations in the order listed (`R = R1·R2·R3`, column vectors, degrees).
//! Position channels, on any joint, replace the matching component of the joint's OFFSET:
//! Bandai Namco files put the constant bone offset in every joint's position channels (so
//! adding would double it) and also move `joint_Root`; CMU roots have OFFSET 0, so either
//! reading gives the same result there.

use super::skeleton::{axis_rotation, fk_frame, mat_to_quat, parse_finite, Mat3, IDENTITY};
use super::{Family, IngestError, IngestErrorKind, Motion, Skeleton};
use std::path::Path;

/// CMU units: 1 unit = 1/0.45 inch = 2.54 / 0.45 cm.
pub const CMU_UNIT_M: f64 = 0.0254 / 0.45;

/// Reserve at most this many frames up front: the `Frames:` claim is not trusted
/// (a header saying 2,000,000,000 with a short body must not allocate for it).
const MAX_RESERVED_FRAMES: usize = 10_000;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Channel {
    Pos(usize),
    Rot(usize),
}

#[derive(Debug)]
struct Joint {
    name: String,
    parent: Option<usize>,
    offset: [f64; 3],
    channels: Vec<Channel>,
}

/// Header tokens with their 1-based line numbers.
struct Tokens<'a> {
    toks: Vec<(&'a str, usize)>,
    pos: usize,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self, path: &Path, what: &str) -> Result<(&'a str, usize), IngestError> {
        match self.toks.get(self.pos) {
            Some(t) => {
                self.pos += 1;
                Ok(*t)
            }
            None => Err(IngestError::new(
                path,
                Some(self.last_line),
                IngestErrorKind::TruncatedHeader,
                format!("header ended while expecting {what}"),
            )),
        }
    }
    fn number(&mut self, path: &Path, what: &str) -> Result<f64, IngestError> {
        let (tok, line) = self.next(path, what)?;
        parse_finite(tok).map_err(|(kind, m)| IngestError::new(path, Some(line), kind, m))
    }
}

fn syntax(path: &Path, line: usize, msg: String) -> IngestError {
    IngestError::new(path, Some(line), IngestErrorKind::Syntax, msg)
}

/// Parse the HIERARCHY section (tokens before `MOTION`) into joints (End Sites dropped).
fn parse_hierarchy(path: &Path, t: &mut Tokens) -> Result<Vec<Joint>, IngestError> {
    let (tok, line) = t.next(path, "HIERARCHY")?;
    if tok != "HIERARCHY" {
        return Err(syntax(
            path,
            line,
            format!("expected HIERARCHY, found {tok:?}"),
        ));
    }
    let mut joints: Vec<Joint> = Vec::new();
    // Stack of open blocks: Some(joint index) or None for an End Site.
    let mut stack: Vec<Option<usize>> = Vec::new();
    loop {
        if stack.is_empty() && !joints.is_empty() {
            break; // root block closed
        }
        let (tok, line) = t.next(path, "a joint block")?;
        match tok {
            "ROOT" | "JOINT" => {
                if (tok == "ROOT") != stack.is_empty() {
                    return Err(syntax(path, line, format!("unexpected {tok}")));
                }
                let (first, name_line) = t.next(path, "a joint name")?;
                // 3ds Max Biped names have spaces (`Bip01 L Thigh`): a name runs to the
                // brace or the end of its line.
                let mut name = first.to_string();
                while let Some(&(tok, l)) = t.toks.get(t.pos) {
                    if l != name_line || tok == "{" {
                        break;
                    }
                    name.push(' ');
                    name.push_str(tok);
                    t.pos += 1;
                }
                let parent = stack.last().copied().flatten();
                if !stack.is_empty() && parent.is_none() {
                    return Err(syntax(path, line, "JOINT inside an End Site".into()));
                }
                expect_brace(path, t)?;
                joints.push(Joint {
                    name,
                    parent,
                    offset: [0.0; 3],
                    channels: Vec::new(),
                });
                stack.push(Some(joints.len() - 1));
            }
            "End" => {
                let (site, l) = t.next(path, "Site")?;
                if site != "Site" || stack.is_empty() {
                    return Err(syntax(path, l, format!("unexpected End {site}")));
                }
                expect_brace(path, t)?;
                stack.push(None);
            }
            "OFFSET" => {
                let off = [
                    t.number(path, "OFFSET x")?,
                    t.number(path, "OFFSET y")?,
                    t.number(path, "OFFSET z")?,
                ];
                match stack.last() {
                    Some(Some(j)) => joints[*j].offset = off,
                    Some(None) => {} // End Site offset: not a joint, not needed for positions.
                    None => return Err(syntax(path, line, "OFFSET outside a joint".into())),
                }
            }
            "CHANNELS" => {
                let (n, l) = t.next(path, "channel count")?;
                let n: usize = n
                    .parse()
                    .map_err(|_| syntax(path, l, format!("bad channel count {n:?}")))?;
                let Some(Some(j)) = stack.last().copied() else {
                    return Err(syntax(path, line, "CHANNELS outside a joint".into()));
                };
                if n > 6 {
                    return Err(IngestError::new(
                        path,
                        Some(l),
                        IngestErrorKind::ChannelCount,
                        format!("{n} channels on one joint (at most 6)"),
                    ));
                }
                for _ in 0..n {
                    let (c, cl) = t.next(path, "a channel name")?;
                    let ch = match c.to_ascii_lowercase().as_str() {
                        "xposition" => Channel::Pos(0),
                        "yposition" => Channel::Pos(1),
                        "zposition" => Channel::Pos(2),
                        "xrotation" => Channel::Rot(0),
                        "yrotation" => Channel::Rot(1),
                        "zrotation" => Channel::Rot(2),
                        _ => {
                            // Fewer names than the count claims: we ran into the next keyword.
                            return Err(IngestError::new(
                                path,
                                Some(cl),
                                IngestErrorKind::ChannelCount,
                                format!("CHANNELS {n}: {c:?} is not a channel name"),
                            ));
                        }
                    };
                    joints[j].channels.push(ch);
                }
            }
            "}" => {
                stack.pop();
            }
            _ => return Err(syntax(path, line, format!("unexpected token {tok:?}"))),
        }
    }
    Ok(joints)
}

fn expect_brace(path: &Path, t: &mut Tokens) -> Result<(), IngestError> {
    let (tok, line) = t.next(path, "{")?;
    if tok == "{" {
        Ok(())
    } else {
        Err(syntax(path, line, format!("expected {{, found {tok:?}")))
    }
}

/// Value after the colon of a `Frames:` / `Frame Time:` line (any whitespace, tabs).
fn after_colon<'a>(line: &'a str, key: &str) -> Option<&'a str> {
    let (k, v) = line.split_once(':')?;
    (k.split_whitespace().collect::<Vec<_>>().join(" ") == key).then(|| v.trim())
}

/// Which known family a BVH skeleton is, from its joint names.
pub fn family_from_names(names: &[String]) -> Family {
    let has = |n: &str| names.iter().any(|x| x == n);
    if has("joint_Root") && has("UpperLeg_L") && has("LowerArm_R") {
        Family::BandaiNamco
    } else if has("LeftHip") && has("LeftKnee") && has("lowerback") {
        Family::CmuBvhMax
    } else if has("LeftUpLeg") && has("LHipJoint") && has("LowerBack") {
        Family::CmuBvhMb
    } else {
        Family::Unknown
    }
}

/// Metres per file unit: by family; for unknown files, the candidate unit (m, cm, mm,
/// inch, CMU unit) that makes the rest pose closest to 1.7 m tall. That heuristic is a guess:
/// a crouching rest pose or a non-human skeleton fools it.
fn unit_scale(family: Family, joints: &[Joint]) -> f64 {
    match family {
        Family::CmuBvhMax | Family::CmuBvhMb => CMU_UNIT_M,
        Family::BandaiNamco => 0.01,
        _ => {
            let mut y = vec![0.0f64; joints.len()];
            for (j, joint) in joints.iter().enumerate() {
                y[j] = joint.parent.map_or(0.0, |p| y[p]) + joint.offset[1];
            }
            let lo = y.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let height = (hi - lo).max(1e-9);
            [1.0, 0.01, 0.001, 0.0254, CMU_UNIT_M]
                .into_iter()
                .min_by(|a, b| {
                    let da = (a * height / 1.7).ln().abs();
                    let db = (b * height / 1.7).ln().abs();
                    da.total_cmp(&db)
                })
                .unwrap_or(1.0)
        }
    }
}

/// Parse BVH text into a [`Motion`] on its own skeleton (metres, source frame rate).
pub fn parse(path: &Path, text: &str) -> Result<Motion, IngestError> {
    let lines: Vec<&str> = text.lines().collect();
    if lines.iter().all(|l| l.trim().is_empty()) {
        return Err(IngestError::new(
            path,
            None,
            IngestErrorKind::Empty,
            "empty file".into(),
        ));
    }
    let motion_at = lines.iter().position(|l| l.trim() == "MOTION");
    let header_end = motion_at.unwrap_or(lines.len());
    let header: Vec<(&str, usize)> = lines[..header_end]
        .iter()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| (t, i + 1)))
        .collect();
    let mut toks = Tokens {
        last_line: header.last().map_or(1, |t| t.1),
        toks: header,
        pos: 0,
    };
    let joints = parse_hierarchy(path, &mut toks)?;
    if let Some((tok, line)) = toks.toks.get(toks.pos) {
        return Err(syntax(
            path,
            *line,
            format!("unexpected {tok:?} after the hierarchy"),
        ));
    }
    let Some(motion_at) = motion_at else {
        return Err(IngestError::new(
            path,
            Some(lines.len()),
            IngestErrorKind::TruncatedHeader,
            "no MOTION section".into(),
        ));
    };

    // `Frames:` and `Frame Time:` lines (skipping blank lines).
    let mut li = motion_at + 1;
    let mut header_value = |key: &str| -> Result<(&str, usize), IngestError> {
        while li < lines.len() && lines[li].trim().is_empty() {
            li += 1;
        }
        let Some(line) = lines.get(li) else {
            return Err(IngestError::new(
                path,
                Some(lines.len()),
                IngestErrorKind::TruncatedHeader,
                format!("file ends before {key}:"),
            ));
        };
        li += 1;
        match after_colon(line, key) {
            Some(v) => Ok((v, li)),
            None => Err(syntax(path, li, format!("expected {key}:, found {line:?}"))),
        }
    };
    let (frames_tok, frames_line) = header_value("Frames")?;
    let claimed: usize = frames_tok
        .parse()
        .map_err(|_| syntax(path, frames_line, format!("bad frame count {frames_tok:?}")))?;
    let (ft_tok, ft_line) = header_value("Frame Time")?;
    let frame_time =
        parse_finite(ft_tok).map_err(|(kind, m)| IngestError::new(path, Some(ft_line), kind, m))?;
    if frame_time <= 0.0 || frame_time > super::resample::MAX_FRAME_SECONDS {
        return Err(IngestError::new(
            path,
            Some(ft_line),
            IngestErrorKind::FrameTime,
            format!(
                "frame time {frame_time} s is not in (0, {}] s",
                super::resample::MAX_FRAME_SECONDS
            ),
        ));
    }
    if claimed == 0 {
        return Err(IngestError::new(
            path,
            Some(frames_line),
            IngestErrorKind::Empty,
            "Frames: 0".into(),
        ));
    }

    let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
    let family = family_from_names(&names);
    let scale = unit_scale(family, &joints);
    let parents: Vec<Option<usize>> = joints.iter().map(|j| j.parent).collect();
    let n_channels: usize = joints.iter().map(|j| j.channels.len()).sum();
    let nj = joints.len();

    let reserve = claimed.min(MAX_RESERVED_FRAMES);
    let mut positions = Vec::with_capacity(reserve * nj);
    let mut rotations = Vec::with_capacity(reserve * nj);
    let mut root_translation = Vec::with_capacity(reserve);
    let mut values = Vec::with_capacity(n_channels);
    let mut local_rot: Vec<Mat3> = vec![IDENTITY; nj];
    let mut local_trans: Vec<[f64; 3]> = vec![[0.0; 3]; nj];
    let mut globals = Vec::with_capacity(nj);
    let mut read = 0usize;
    let mut line_no = li; // 1-based number of the last line consumed
    for (i, line) in lines.iter().enumerate().skip(li) {
        if read == claimed {
            break; // trailing lines beyond the claim are ignored
        }
        line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        values.clear();
        for tok in line.split_whitespace() {
            let v = parse_finite(tok)
                .map_err(|(kind, m)| IngestError::new(path, Some(line_no), kind, m))?;
            values.push(v);
        }
        if values.len() != n_channels {
            return Err(IngestError::new(
                path,
                Some(line_no),
                IngestErrorKind::ChannelCount,
                format!(
                    "{} values, the hierarchy declares {n_channels}",
                    values.len()
                ),
            ));
        }
        let mut k = 0;
        for (j, joint) in joints.iter().enumerate() {
            let mut r = IDENTITY;
            let mut t = joint.offset;
            for ch in &joint.channels {
                match *ch {
                    Channel::Pos(a) => t[a] = values[k],
                    Channel::Rot(a) => {
                        r = super::skeleton::mat_mul(&r, &axis_rotation(a, values[k].to_radians()))
                    }
                }
                k += 1;
            }
            local_rot[j] = r;
            local_trans[j] = [t[0] * scale, t[1] * scale, t[2] * scale];
            let q = mat_to_quat(&r);
            rotations.push([q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]);
        }
        fk_frame(
            &parents,
            &local_rot,
            &local_trans,
            &mut globals,
            &mut positions,
        );
        let root = positions[positions.len() - nj];
        root_translation.push(root);
        read += 1;
    }
    if read < claimed {
        return Err(IngestError::new(
            path,
            Some(line_no + 1),
            IngestErrorKind::TruncatedMotion,
            format!("Frames: {claimed} but the file holds {read}"),
        ));
    }
    Ok(Motion {
        source: path.to_path_buf(),
        fps: (1.0 / frame_time) as f32,
        skeleton: Skeleton {
            names,
            parents,
            offsets: joints
                .iter()
                .map(|j| {
                    let o = j.offset;
                    [
                        (o[0] * scale) as f32,
                        (o[1] * scale) as f32,
                        (o[2] * scale) as f32,
                    ]
                })
                .collect(),
        },
        family,
        positions,
        rotations: Some(rotations),
        root_translation: Some(root_translation),
        bvh: Some(super::BvhLayout {
            channels: joints
                .iter()
                .map(|j| {
                    j.channels
                        .iter()
                        .map(|c| match *c {
                            Channel::Pos(a) => a as u8,
                            Channel::Rot(a) => 3 + a as u8,
                        })
                        .collect()
                })
                .collect(),
            unit_m: scale as f32,
        }),
        joint_map: None,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{load_bytes, load_file, test_data, LoadOptions};

    fn joint(m: &Motion, name: &str) -> usize {
        m.skeleton.names.iter().position(|n| n == name).expect(name)
    }

    /// Max deviation (m) of every bone's length over all frames from its frame-0 length,
    /// skipping bones that end at a joint named in `not_bones` (e.g. Bandai's
    /// `joint_Root -> Hips`, which carries the global translation, not a bone).
    pub(crate) fn bone_length_drift(m: &Motion, not_bones: &[&str]) -> f32 {
        let mut worst = 0.0f32;
        let f0 = m.frame(0).to_vec();
        for f in 0..m.frames() {
            let fr = m.frame(f);
            for (j, p) in m.skeleton.parents.iter().enumerate() {
                if let Some(p) = p.filter(|_| !not_bones.contains(&m.skeleton.names[j].as_str())) {
                    let len = |a: [f32; 3], b: [f32; 3]| {
                        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                            .sqrt()
                    };
                    worst = worst.max((len(fr[j], fr[p]) - len(f0[j], f0[p])).abs());
                }
            }
        }
        worst
    }

    #[test]
    fn cmu_02_01_walk() {
        let Some(dir) = test_data("cmu-bvh-cgspeed") else {
            return;
        };
        let m = load_file(&dir.join("02_01.bvh"), &LoadOptions::default()).unwrap();
        assert_eq!(m.frames(), 343);
        assert!((m.fps - 120.0).abs() < 0.1, "fps {}", m.fps);
        assert_eq!(m.family, Family::CmuBvhMb);
        assert_eq!(m.skeleton.len(), 31);
        let (hips, head, lfoot) = (joint(&m, "Hips"), joint(&m, "Head"), joint(&m, "LeftFoot"));
        let f = m.frame(0);
        assert!(
            (0.8..1.1).contains(&f[hips][1]),
            "hips height {}",
            f[hips][1]
        );
        assert!(f[head][1] > f[hips][1] + 0.4);
        assert!(f[lfoot][1] < 0.2, "left ankle height {}", f[lfoot][1]);
        assert!(bone_length_drift(&m, &[]) < 1e-3);
    }

    #[test]
    fn cmu_max_release_frame_counts() {
        let Some(dir) = test_data("cmu-bvh-cgspeed") else {
            return;
        };
        for (file, frames) in [("131_01.bvh", 994), ("131_03.bvh", 1102)] {
            let m = load_file(&dir.join(file), &LoadOptions::default()).unwrap();
            assert_eq!(m.frames(), frames, "{file}");
            assert_eq!(m.family, Family::CmuBvhMax);
            assert!((m.fps - 120.0).abs() < 0.1);
            let hips = m.frame(0)[joint(&m, "Hips")][1];
            assert!((0.8..1.1).contains(&hips), "{file}: hips {hips}");
        }
    }

    #[test]
    fn bandai_gz_take() {
        let Some(dir) = test_data("bandai-namco-research/dataset-1") else {
            return;
        };
        let m = load_file(
            &dir.join("dataset-1_bow_active_001.bvh.gz"),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(m.frames(), 128);
        assert!((m.fps - 30.0).abs() < 0.01);
        assert_eq!(m.family, Family::BandaiNamco);
        assert_eq!(m.skeleton.len(), 22);
        let f = m.frame(0);
        let hips = f[joint(&m, "Hips")][1];
        assert!((0.8..1.1).contains(&hips), "hips {hips}");
        assert!(f[joint(&m, "Head")][1] > hips + 0.4);
        assert!(f[joint(&m, "Toes_L")][1] < 0.15);
        assert!(bone_length_drift(&m, &["Hips"]) < 1e-3);
    }

    #[test]
    fn bandai_moving_joint_root_is_applied() {
        // In dash takes joint_Root's Z position carries forward travel (README).
        let Some(dir) = test_data("bandai-namco-research/dataset-1") else {
            return;
        };
        let m = load_file(
            &dir.join("dataset-1_dash_normal_001.bvh.gz"),
            &LoadOptions::default(),
        )
        .unwrap();
        let root = joint(&m, "joint_Root");
        let last = m.frames() - 1;
        let travel = (m.frame(last)[root][2] - m.frame(0)[root][2]).abs();
        let hips = joint(&m, "Hips");
        let dx = m.frame(last)[hips][0] - m.frame(0)[hips][0];
        let dz = m.frame(last)[hips][2] - m.frame(0)[hips][2];
        eprintln!("joint_Root travel {travel} m, hips travel {}", dx.hypot(dz));
        assert!(dx.hypot(dz) > 1.0, "a dash moves the hips");
        assert!(bone_length_drift(&m, &["Hips"]) < 1e-3);
    }

    // ---- broken input, derived from a real CMU header ----

    const HEADER: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.000000 0.000000 0.000000\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation \n\tJOINT LHipJoint\n\t{\n\t\tOFFSET 0 0 0\n\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n\t\tJOINT LeftUpLeg\n\t\t{\n\t\t\tOFFSET 1.363060 -1.794630 0.839290\n\t\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0.000000 0.000000 0.000000\n\t\t\t}\n\t\t}\n\t}\n}\n";
    // Lines: HEADER has 20 lines; MOTION is 21, Frames 22, Frame Time 23, data from 24.
    const ROW: &str = "9.3722 17.8693 -17.3198 -3.2224 -6.1361 1.3015 -0 1.2e-06 0 12.5 -3 4\n";

    fn bvh(frames: &str, time: &str, rows: &[&str]) -> String {
        format!(
            "{HEADER}MOTION\nFrames: {frames}\nFrame Time:\t{time}\n{}",
            rows.concat()
        )
    }

    fn err(text: &str) -> IngestError {
        load_bytes(Path::new("t.bvh"), text.as_bytes(), &LoadOptions::default()).unwrap_err()
    }

    #[test]
    fn small_valid_file_parses() {
        let m = load_bytes(
            Path::new("t.bvh"),
            bvh("2", ".0083333", &[ROW, ROW]).as_bytes(),
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!((m.frames(), m.skeleton.len()), (2, 3)); // End Site is not a joint
    }

    #[test]
    fn truncated_header() {
        let cut = &HEADER[..HEADER.find("End Site").unwrap()];
        let e = err(cut);
        assert_eq!(e.kind, IngestErrorKind::TruncatedHeader);
        assert_eq!(e.line, Some(13));
        let e = err(HEADER); // hierarchy complete, no MOTION
        assert_eq!(e.kind, IngestErrorKind::TruncatedHeader);
        let e = err(&format!("{HEADER}MOTION\nFrames: 2\n"));
        assert_eq!(e.kind, IngestErrorKind::TruncatedHeader);
    }

    #[test]
    fn truncated_motion() {
        let e = err(&bvh("3", "0.008333", &[ROW, ROW]));
        assert_eq!(
            (e.kind, e.line),
            (IngestErrorKind::TruncatedMotion, Some(26))
        );
    }

    #[test]
    fn huge_frame_claim_does_not_preallocate() {
        let e = err(&bvh("2000000000", "0.008333", &[ROW]));
        assert_eq!(e.kind, IngestErrorKind::TruncatedMotion);
    }

    #[test]
    fn channel_count() {
        let short = "9.3722 17.8693 -17.3198 -3.2224 -6.1361 1.3015 -0 1.2e-06 0 12.5 -3\n";
        let e = err(&bvh("2", "0.008333", &[ROW, short]));
        assert_eq!((e.kind, e.line), (IngestErrorKind::ChannelCount, Some(25)));
        let bad_decl = HEADER.replace(
            "CHANNELS 3 Zrotation Yrotation Xrotation\n\t\tJOINT",
            "CHANNELS 4 Zrotation Yrotation Xrotation\n\t\tJOINT",
        );
        let e = err(&format!(
            "{bad_decl}MOTION\nFrames: 1\nFrame Time: 0.01\n{ROW}"
        ));
        assert_eq!((e.kind, e.line), (IngestErrorKind::ChannelCount, Some(10)));
    }

    #[test]
    fn non_finite() {
        for bad in ["nan", "inf", "1e999"] {
            let row = ROW.replace("12.5", bad);
            let e = err(&bvh("2", "0.008333", &[ROW, &row]));
            assert_eq!(
                (e.kind, e.line),
                (IngestErrorKind::NonFinite, Some(25)),
                "{bad}"
            );
        }
    }

    #[test]
    fn values_too_large_for_metres_are_refused() {
        // Finite as read, but 1e300 units overflow f32 metres: an error naming the frame,
        // not an infinite position reaching the graph.
        let row = ROW.replacen("9.3722", "1e300", 1);
        let e = err(&bvh("2", "0.008333", &[ROW, &row]));
        assert_eq!(e.kind, IngestErrorKind::NonFinite);
        assert!(e.to_string().contains("frame 1"), "{e}");
    }

    #[test]
    fn positions_past_what_a_blob_holds_are_refused() {
        // Finite in f32 metres, but past the runtime's 1e6 m: a blob would refuse it, so
        // the file is refused here instead, naming the frame (`--skip-bad` passes it over).
        for far in ["1e10", "-4e9"] {
            let row = ROW.replacen("9.3722", far, 1);
            let e = err(&bvh("2", "0.008333", &[ROW, &row]));
            assert_eq!(e.kind, IngestErrorKind::OutOfRange, "{far}");
            assert!(
                e.to_string().contains("frame 1") && e.to_string().contains("past 1e6 m"),
                "{e}"
            );
        }
    }

    #[test]
    fn frame_time() {
        // Over a second a frame is not motion capture (and resampling it would multiply
        // the frames: a fuzzed DeepMimic duration of 3.3e6 s asked for gigabytes).
        for bad in ["0", "-0.0083", "0.0", "2.5"] {
            let e = err(&bvh("1", bad, &[ROW]));
            assert_eq!(
                (e.kind, e.line),
                (IngestErrorKind::FrameTime, Some(23)),
                "{bad}"
            );
        }
    }

    #[test]
    fn empty_and_syntax() {
        assert_eq!(err("").kind, IngestErrorKind::Empty);
        assert_eq!(err("  \n\n").kind, IngestErrorKind::Empty);
        assert_eq!(err(&bvh("0", "0.01", &[])).kind, IngestErrorKind::Empty);
        let e = err(&bvh("1", "0.01", &["1 2 x 4 5 6 7 8 9 10 11 12\n"]));
        assert_eq!((e.kind, e.line), (IngestErrorKind::Syntax, Some(24)));
    }

    #[test]
    fn gzip_truncated() {
        use flate2::{write::GzEncoder, Compression};
        use std::io::Write;
        let mut enc = GzEncoder::new(Vec::new(), Compression::default());
        enc.write_all(bvh("2", "0.008333", &[ROW, ROW]).as_bytes())
            .unwrap();
        let gz = enc.finish().unwrap();
        let ok = crate::decompress(Path::new("t.bvh.gz"), gz.clone()).unwrap();
        assert!(ok.starts_with(b"HIERARCHY"));
        let cut = gz[..gz.len() / 2].to_vec();
        let e = crate::decompress(Path::new("t.bvh.gz"), cut).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::Gzip);
        // The magic bytes decide, not the extension.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("looks_plain.bvh");
        std::fs::write(&p, &gz).unwrap();
        assert_eq!(load_file(&p, &LoadOptions::default()).unwrap().frames(), 2);
        let cut_path = dir.path().join("cut.bvh.gz");
        std::fs::write(&cut_path, &gz[..gz.len() - 9]).unwrap(); // lose the CRC trailer
        let e = load_file(&cut_path, &LoadOptions::default()).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::Gzip);
    }
}
