//! Resampling a [`Motion`] to another frame rate.
//!
//! Positions (and the root translation) are interpolated linearly, rotations by slerp.
//! Linear interpolation of positions shortens a rotating bone slightly between two source
//! frames (chord vs arc); at mocap rates that is well under a millimetre.

use super::skeleton::slerp;
use super::{IngestError, IngestErrorKind, Motion};
use std::path::Path;

/// Where output time `t` falls between source frames: `(i, alpha)` meaning
/// `(1 - alpha) * frame[i] + alpha * frame[i + 1]` (with `i + 1` clamped to the last frame).
pub fn locate(src_times: &[f64], t: f64, cursor: &mut usize) -> (usize, f32) {
    let last = src_times.len().saturating_sub(1);
    while *cursor < last && src_times[*cursor + 1] <= t {
        *cursor += 1;
    }
    let i = *cursor;
    if i >= last {
        return (last, 0.0);
    }
    let span = src_times[i + 1] - src_times[i];
    let alpha = if span > 0.0 {
        ((t - src_times[i]) / span).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (i, alpha as f32)
}

/// The longest frame the readers accept (s): slower than one frame a second is not motion
/// capture, and resampling such a file to a usual rate would multiply its frames.
pub const MAX_FRAME_SECONDS: f64 = 1.0;
/// The most frames one take may have once resampled (over 18 hours at 30 fps): a bound on
/// the memory a file can make the builder ask for.
pub const MAX_TAKE_FRAMES: f64 = 2_000_000.0;

/// Refuses a resampling to `fps` of a take lasting `seconds` that would give more than
/// [`MAX_TAKE_FRAMES`] frames.
pub fn check_length(path: &Path, seconds: f64, fps: f64) -> Result<(), IngestError> {
    let frames = seconds * fps;
    if frames.is_finite() && frames <= MAX_TAKE_FRAMES {
        return Ok(());
    }
    Err(IngestError::new(
        path,
        None,
        IngestErrorKind::FrameTime,
        format!(
            "{seconds:.0} s at {fps} fps would be {frames:.0} frames, more than a take may have \
             ({MAX_TAKE_FRAMES})"
        ),
    ))
}

/// Output frame times for a clip spanning `[0, duration]` at `fps` (the end is included
/// when it falls on a frame, within a small tolerance).
pub fn output_times(duration: f64, fps: f64) -> Vec<f64> {
    if fps.is_nan() || fps <= 0.0 || !duration.is_finite() || duration < 0.0 {
        return vec![0.0];
    }
    let n = (duration * fps + 1e-4).floor() as usize + 1;
    (0..n).map(|i| i as f64 / fps).collect()
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Resample `m`, whose frame `i` is at time `src_times[i]` (seconds, non-decreasing),
/// to a uniform `fps`.
pub fn resample_timed(m: &Motion, src_times: &[f64], fps: f32) -> Motion {
    let nj = m.skeleton.len();
    let frames = m.frames().min(src_times.len());
    if frames == 0 || nj == 0 || fps.is_nan() || fps <= 0.0 {
        return m.clone();
    }
    let times = output_times(src_times[frames - 1] - src_times[0], fps as f64);
    let mut positions = Vec::with_capacity(times.len() * nj);
    let mut rotations = m
        .rotations
        .as_ref()
        .map(|_| Vec::with_capacity(times.len() * nj));
    let mut root = m
        .root_translation
        .as_ref()
        .map(|_| Vec::with_capacity(times.len()));
    let mut cursor = 0;
    for t in &times {
        let (i, a) = locate(&src_times[..frames], src_times[0] + t, &mut cursor);
        let k = (i + 1).min(frames - 1);
        for j in 0..nj {
            positions.push(lerp3(m.positions[i * nj + j], m.positions[k * nj + j], a));
        }
        if let (Some(out), Some(src)) = (rotations.as_mut(), m.rotations.as_ref()) {
            for j in 0..nj {
                out.push(slerp(src[i * nj + j], src[k * nj + j], a));
            }
        }
        if let (Some(out), Some(src)) = (root.as_mut(), m.root_translation.as_ref()) {
            out.push(lerp3(src[i], src[k], a));
        }
    }
    Motion {
        source: m.source.clone(),
        fps,
        skeleton: m.skeleton.clone(),
        family: m.family,
        positions,
        rotations,
        root_translation: root,
        bvh: m.bvh.clone(),
        joint_map: m.joint_map.clone(),
    }
}

/// Resample a uniformly sampled motion (at `m.fps`) to `fps`. Same rate: a plain copy.
pub fn resample(m: &Motion, fps: f32) -> Motion {
    if (m.fps - fps).abs() < 1e-6 || m.fps.is_nan() || m.fps <= 0.0 {
        return m.clone();
    }
    let times: Vec<f64> = (0..m.frames()).map(|i| i as f64 / m.fps as f64).collect();
    resample_timed(m, &times, fps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Family, Skeleton};
    use std::path::PathBuf;

    #[test]
    fn a_take_too_long_once_resampled_is_refused() {
        let p = Path::new("long.bvh");
        assert!(check_length(p, 60.0, 30.0).is_ok());
        let e = check_length(p, 1e6, 30.0).unwrap_err();
        assert_eq!(e.kind, IngestErrorKind::FrameTime);
        assert!(e.to_string().contains("30000000 frames"), "{e}");
        assert!(check_length(p, f64::INFINITY, 30.0).is_err());
    }

    fn line_motion(frames: usize, fps: f32) -> Motion {
        Motion {
            source: PathBuf::from("x"),
            fps,
            skeleton: Skeleton {
                names: vec!["a".into()],
                parents: vec![None],
                offsets: vec![[0.0; 3]],
            },
            family: Family::Unknown,
            positions: (0..frames).map(|i| [i as f32, 0.0, 0.0]).collect(),
            rotations: None,
            root_translation: None,
            bvh: None,
            joint_map: None,
        }
    }

    #[test]
    fn halves_and_doubles_rate() {
        // 121 frames at 120 Hz span 1 s: 61 frames at 60 Hz, 241 at 240 Hz.
        let m = line_motion(121, 120.0);
        let down = resample(&m, 60.0);
        assert_eq!(down.frames(), 61);
        assert_eq!(down.frame(1)[0][0], 2.0);
        let up = resample(&m, 240.0);
        assert_eq!(up.frames(), 241);
        assert!((up.frame(1)[0][0] - 0.5).abs() < 1e-5);
    }

    #[test]
    fn uneven_source_times() {
        let m = line_motion(3, 1.0);
        let r = resample_timed(&m, &[0.0, 0.5, 2.0], 2.0);
        assert_eq!(r.frames(), 5);
        // t = 1.0 lies a third of the way from frame 1 (0.5 s) to frame 2 (2.0 s).
        assert!((r.frame(2)[0][0] - (1.0 + 1.0 / 3.0)).abs() < 1e-5);
    }
}
