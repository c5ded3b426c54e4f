//! Firmware builds only (feature `firmware`): puts `memory.x` where the linker finds it,
//! points `include_bytes!` at the blob named by `MOGRAPH_FW_BLOB`, and sizes the static arena
//! from the queries' own `arena_bytes` on that blob (`MOGRAPH_FW_ARENA_BYTES`).
//!
//! `MOGRAPH_FW_ARENA=<bytes>` overrides the arena size (to test that the firmware refuses
//! to run in too small an arena).
//!
//! With `MOGRAPH_FW_GOLDEN=<golden.json>` the firmware answers the golden file's queries on
//! its blob instead: they are written into `$OUT_DIR/golden.rs` with every float as bits.

use mograph_golden::{Golden, Query};
use mograph_runtime::search::{CompletionOptions, PredictionOptions, SearchMode};
use mograph_runtime::Blob;
use std::fmt::Write;
use std::{env, fs, path::PathBuf};

#[allow(dead_code)]
mod config {
    include!("src/config.rs");
}

/// Arena bytes when the blob does not open (corrupted-blob builds): the firmware must
/// still link and then report the blob error.
const FALLBACK_ARENA: usize = 64 * 1024;

fn main() {
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=src/config.rs");
    println!("cargo:rerun-if-env-changed=MOGRAPH_FW_BLOB");
    println!("cargo:rerun-if-env-changed=MOGRAPH_FW_GOLDEN");
    println!("cargo:rerun-if-env-changed=MOGRAPH_FW_ARENA");
    if env::var_os("CARGO_FEATURE_FIRMWARE").is_none() {
        return;
    }
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x");
    println!("cargo:rustc-link-search={}", out.display());

    let blob = env::var("MOGRAPH_FW_BLOB")
        .expect("set MOGRAPH_FW_BLOB to the .mgb to embed (scripts/firmware does)");
    let blob = fs::canonicalize(&blob).unwrap_or_else(|e| panic!("MOGRAPH_FW_BLOB={blob}: {e}"));
    println!("cargo:rerun-if-changed={}", blob.display());
    let bytes = fs::read(&blob).expect("read blob");
    let opened = Blob::open(&bytes);

    let golden = env::var_os("MOGRAPH_FW_GOLDEN").map(|p| {
        println!("cargo:rerun-if-changed={}", PathBuf::from(&p).display());
        let text = fs::read_to_string(&p).expect("read the golden file");
        serde_json::from_str::<Golden>(&text).expect("parse the golden file")
    });
    let (code, arena) = match (&golden, &opened) {
        (Some(g), Ok(b)) => golden_code(g, b),
        (Some(_), Err(e)) => panic!("the golden blob does not open: {e}"),
        (None, Ok(b)) => (
            "pub static GOLDEN: Option<&[Query]> = None;\n".to_string(),
            config::arena_needed(b),
        ),
        (None, Err(e)) => {
            println!("cargo:warning=blob does not open ({e}); arena {FALLBACK_ARENA} bytes");
            (
                "pub static GOLDEN: Option<&[Query]> = None;\n".to_string(),
                FALLBACK_ARENA,
            )
        }
    };
    fs::write(out.join("golden.rs"), code).expect("write golden.rs");
    // Rounded up to 1 KiB; `MOGRAPH_FW_ARENA` overrides (tests of the budget check).
    let arena = match env::var("MOGRAPH_FW_ARENA") {
        Ok(v) => v.parse().expect("MOGRAPH_FW_ARENA: bytes"),
        Err(_) => arena.div_ceil(1024) * 1024,
    };
    println!("cargo:rustc-env=MOGRAPH_FW_BLOB_PATH={}", blob.display());
    println!("cargo:rustc-env=MOGRAPH_FW_ARENA_BYTES={arena}");
}

fn f(v: f32) -> String {
    format!("f32::from_bits(0x{:08x})", v.to_bits())
}

fn pose(name: &str, p: &[[f32; 3]]) -> String {
    let mut s = format!("static {name}: [[f32; 3]; {}] = [", p.len());
    for q in p {
        write!(s, "[{}, {}, {}],", f(q[0]), f(q[1]), f(q[2])).unwrap();
    }
    s.push_str("];\n");
    s
}

fn mode(m: SearchMode) -> String {
    match m {
        SearchMode::Exact => "SearchMode::Exact".into(),
        SearchMode::Hashed { probes, rerank } => {
            format!("SearchMode::Hashed {{ probes: {probes}, rerank: {rerank} }}")
        }
    }
}

fn restore(r: &mograph_golden::RestoreOpts) -> String {
    format!(
        "RestoreOptions {{ blend: {}, smooth_sigma: {}, smooth_radius: {}, transition: Transition::{:?}, \
         foot_lock: {}, contact_height: {}, contact_speed: {}, lock_blend: {}, lock_radius: {}, \
         foot_lock_rotations: {}, knee_rate: {}, place_end: {} }}",
        r.blend,
        f(r.smooth_sigma),
        r.smooth_radius,
        r.transition,
        r.foot_lock,
        f(r.contact_height),
        f(r.contact_speed),
        r.lock_blend,
        f(r.lock_radius),
        r.foot_lock_rotations,
        f(r.knee_rate),
        r.place_end
    )
}

/// The golden queries as Rust statics, and the arena they need.
fn golden_code(g: &Golden, blob: &Blob) -> (String, usize) {
    let mut s = String::from(
        "use mograph_runtime::restore::{RestoreOptions, Transition};\n\
         use mograph_runtime::search::{CompletionOptions, PredictionOptions, SearchMode};\n",
    );
    let mut qs = String::new();
    let mut arena = 0usize;
    for (i, q) in g.queries.iter().enumerate() {
        match q {
            Query::PoseSearch {
                pose: p,
                mode: m,
                results,
                ..
            } => {
                s += &pose(&format!("P{i}"), p);
                let m: SearchMode = (*m).into();
                arena = arena.max(mograph_runtime::search::PoseSearchJob::arena_bytes(m));
                writeln!(
                    qs,
                    "Query::Search {{ pose: &P{i}, mode: {}, results: {results} }},",
                    mode(m)
                )
                .unwrap();
            }
            Query::Completion {
                start,
                end,
                frames,
                k,
                options,
                restore: r,
                ..
            } => {
                s += &pose(&format!("S{i}"), start);
                s += &pose(&format!("E{i}"), end);
                let o: CompletionOptions = (*options).into();
                arena = arena.max(config::complete_query_bytes(blob, *frames, &o));
                writeln!(
                    qs,
                    "Query::Complete {{ start: &S{i}, end: &E{i}, frames: {frames}, k: {k}, \
                     options: CompletionOptions {{ max_jumps: {}, beam: {}, start_candidates: {}, \
                     end_candidates: {}, candidate_pool: {}, search: {}, speed_tolerance: {}, \
                     min_segment: {}, max_overlap: {}, duration_weight: {}, finished: {}, \
                     slide_weight: {}, placement_weight: {} }}, \
                     restore: {} }},",
                    o.max_jumps,
                    o.beam,
                    o.start_candidates,
                    o.end_candidates,
                    o.candidate_pool,
                    mode(o.search),
                    f(o.speed_tolerance),
                    o.min_segment,
                    f(o.max_overlap),
                    f(o.duration_weight),
                    o.finished,
                    f(o.slide_weight),
                    f(o.placement_weight),
                    restore(r)
                )
                .unwrap();
            }
            Query::Prediction {
                history,
                horizon,
                k,
                options,
                restore: r,
                ..
            } => {
                s += &pose(&format!("H{i}"), history);
                let o: PredictionOptions = (*options).into();
                arena = arena.max(config::predict_query_bytes(blob, *horizon, &o));
                writeln!(
                    qs,
                    "Query::Predict {{ history: &H{i}, horizon: {horizon}, k: {k}, \
                     options: PredictionOptions {{ max_jumps: {}, beam: {}, start_candidates: {}, \
                     start_pool: {}, search: {}, alpha: {}, min_segment: {}, max_overlap: {}, \
                     finished: {}, spread_pool: {} }}, restore: {} }},",
                    o.max_jumps,
                    o.beam,
                    o.start_candidates,
                    o.start_pool,
                    mode(o.search),
                    f(o.alpha),
                    o.min_segment,
                    f(o.max_overlap),
                    o.finished,
                    o.spread_pool,
                    restore(r)
                )
                .unwrap();
            }
        }
    }
    write!(
        s,
        "pub static GOLDEN: Option<&[Query]> = Some(&[\n{qs}]);\n"
    )
    .unwrap();
    (s, arena)
}
