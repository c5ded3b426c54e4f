//! What the C and C# tests share: the golden file flattened to whitespace-separated
//! tokens (floats in shortest round-trip form), so neither program needs a JSON parser,
//! and a runner for the commands that build and run them.

use mograph_golden::{Golden, Mode, Query};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn mode(m: Mode) -> String {
    match m {
        Mode::Exact => "0 0 0".into(),
        Mode::Hashed { probes, rerank } => format!("1 {probes} {rerank}"),
    }
}

fn floats(s: &mut String, p: &[[f32; 3]]) {
    for v in p.iter().flatten() {
        let _ = write!(s, " {v:e}");
    }
    s.push('\n');
}

fn plans(s: &mut String, a: &mograph_golden::PlansAnswer) {
    let _ = writeln!(s, "paths {}", a.paths.len());
    for p in &a.paths {
        let _ = write!(s, "{} {:e}", p.segments.len(), p.cost);
        for [f, l] in &p.segments {
            let _ = write!(s, " {f} {l}");
        }
        s.push('\n');
    }
    match &a.restored {
        Some(r) => {
            let _ = writeln!(
                s,
                "restored {} {} {}",
                r.frames,
                r.arena_bytes,
                r.samples.len()
            );
            for x in &r.samples {
                let _ = write!(s, "{}", x.frame);
                floats(s, &x.pose);
            }
        }
        None => s.push_str("restored 0 0 0\n"),
    }
    match &a.rotated {
        Some(r) => {
            let _ = writeln!(
                s,
                "rotated {} {} {} {} {}",
                r.frames,
                r.arena_bytes,
                r.joints,
                r.slots,
                r.samples.len()
            );
            // Per sample: the frame, the translations, then the rotations (w, x, y, z).
            for x in &r.samples {
                let _ = write!(s, "{}", x.frame);
                for v in x
                    .translations
                    .iter()
                    .flatten()
                    .chain(x.rotations.iter().flatten())
                {
                    let _ = write!(s, " {v:e}");
                }
                s.push('\n');
            }
        }
        None => s.push_str("rotated 0 0 0 0 0\n"),
    }
}

/// A query's restore options, in the order both programs read them.
fn restore_line(s: &mut String, r: &mograph_golden::RestoreOpts) {
    let _ = writeln!(
        s,
        "restore {} {:e} {} {} {} {:e} {:e} {} {:e} {:e} {} {}",
        r.blend,
        r.smooth_sigma,
        r.smooth_radius,
        r.transition.code(),
        r.foot_lock as u32,
        r.contact_height,
        r.contact_speed,
        r.lock_blend,
        r.lock_radius,
        r.knee_rate,
        r.place_end as u32,
        r.foot_lock_rotations as u32
    );
}

/// The golden file as tokens for `test.c` and `GoldenTest.cs`.
pub fn flatten(g: &Golden) -> String {
    let mut s = String::new();
    let t = g.tolerance;
    let _ = writeln!(s, "joints {}", g.joints);
    let blob = mograph_golden::blob_bytes(g);
    let floor = mograph_runtime::Blob::open(&blob)
        .expect("golden blob")
        .floor_height();
    // -1 for a blob that keeps its takes' heights (the C side then expects NaN).
    let _ = writeln!(s, "floor {:e}", floor.unwrap_or(-1.0));
    let _ = writeln!(
        s,
        "tolerance {:e} {:e} {:e} {:e}",
        t.distance, t.cost, t.position, t.rotation
    );
    for q in &g.queries {
        match q {
            Query::PoseSearch {
                name,
                pose,
                mode: m,
                results,
                arena_bytes,
                answer,
                ..
            } => {
                let _ = writeln!(s, "search {name} {} {results}", mode(*m));
                s.push_str("pose");
                floats(&mut s, pose);
                let _ = writeln!(s, "arena_bytes {arena_bytes}");
                let _ = writeln!(s, "matches {}", answer.matches.len());
                for m in &answer.matches {
                    let _ = writeln!(s, "{} {:e}", m.frame, m.distance);
                }
            }
            Query::Completion {
                name,
                start,
                end,
                frames,
                k,
                options: o,
                restore: r,
                arena_bytes,
                answer,
                ..
            } => {
                let _ = writeln!(s, "completion {name} {frames} {k}");
                let _ = writeln!(
                    s,
                    "options {} {} {} {} {} {} {:e} {} {:e} {:e} {} {:e} {:e}",
                    o.max_jumps,
                    o.beam,
                    o.start_candidates,
                    o.end_candidates,
                    o.candidate_pool,
                    mode(o.search),
                    o.speed_tolerance,
                    o.min_segment,
                    o.max_overlap,
                    o.duration_weight,
                    o.finished,
                    o.slide_weight,
                    o.placement_weight
                );
                restore_line(&mut s, r);
                s.push_str("start");
                floats(&mut s, start);
                s.push_str("end");
                floats(&mut s, end);
                let _ = writeln!(s, "arena_bytes {arena_bytes}");
                plans(&mut s, answer);
            }
            Query::Prediction {
                name,
                history,
                observed,
                horizon,
                k,
                options: o,
                restore: r,
                arena_bytes,
                answer,
                ..
            } => {
                let _ = writeln!(s, "prediction {name} {observed} {horizon} {k}");
                let _ = writeln!(
                    s,
                    "options {} {} {} {} {} {:e} {} {:e} {} {}",
                    o.max_jumps,
                    o.beam,
                    o.start_candidates,
                    o.start_pool,
                    mode(o.search),
                    o.alpha,
                    o.min_segment,
                    o.max_overlap,
                    o.finished,
                    o.spread_pool
                );
                restore_line(&mut s, r);
                s.push_str("history");
                floats(&mut s, history);
                let _ = writeln!(s, "arena_bytes {arena_bytes}");
                plans(&mut s, answer);
            }
        }
    }
    s.push_str("end\n");
    s
}

pub fn run(cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// Builds the library (static and shared) into `target/capi-c`, a target dir of its own:
/// the outer `cargo test` holds the lock on the default one. Returns that dir.
pub fn build_library() -> PathBuf {
    let root = root();
    let td = root.join("target/capi-c");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    run(Command::new(cargo)
        .args(["build", "-q", "-p", "mograph-capi", "--target-dir"])
        .arg(&td)
        .current_dir(&root));
    td
}
