//! The golden file agrees with the native runtime, and its blob with a fresh build.
//!
//! Re-bless after an intended change: `MOGRAPH_BLESS=1 cargo test -p mograph-golden`
//! (rewrites `tests/golden/cmu30.mgb` from the bundled data and `tests/golden/golden.json`
//! from the native runtime's answers; review the diff before committing).

use clap::Parser;
use mograph::pipeline;
use mograph_golden::*;

fn bless() -> bool {
    std::env::var_os("MOGRAPH_BLESS").is_some_and(|v| v == "1")
}

/// The command that makes the golden blob (run from the repository root).
pub const BUILD: &str =
    "mograph build data/cmu --fps 30 --transition-net data/nets/cmu-30fps.mgtn --out tests/golden/cmu30.mgb";

/// What [`BUILD`] writes. Sequence names record the input paths as given, so the build runs
/// from the repository root on `data/cmu`, as the command does (every other path in these
/// tests is absolute).
fn fresh_blob() -> Vec<u8> {
    std::env::set_current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).unwrap();
    let cli = mograph::cli::Cli::parse_from(BUILD.split_whitespace());
    let mograph::cli::Command::Build(args) = cli.command else {
        unreachable!("BUILD is a build command")
    };
    let mut options = args.options().expect("the golden build options");
    let net = std::fs::read(args.transition_net.as_ref().unwrap()).expect("the bundled network");
    options.transition = pipeline::NetSource::Section(net);
    pipeline::build(&args.inputs, &options).expect("build").blob
}

#[test]
fn golden_blob_is_the_deterministic_build_of_the_bundled_data() {
    let path = dir().join("cmu30.mgb");
    let fresh = fresh_blob();
    if bless() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let stored = std::fs::read(&path).expect("tests/golden/cmu30.mgb");
    assert!(
        stored == fresh,
        "tests/golden/cmu30.mgb differs from a fresh build of data/cmu at 30 fps \
         ({} vs {} bytes); re-bless with MOGRAPH_BLESS=1 cargo test -p mograph-golden",
        stored.len(),
        fresh.len()
    );
}

#[test]
fn golden_answers_match_the_native_runtime() {
    let bytes = if bless() {
        fresh_blob()
    } else {
        std::fs::read(dir().join("cmu30.mgb")).unwrap()
    };
    let fresh = generate(&bytes, "cmu30.mgb");
    // Floats survive the JSON round trip bit for bit, so every target reads the same inputs.
    let text = to_json(&fresh);
    let back: Golden = serde_json::from_str(&text).unwrap();
    assert_eq!(back, fresh, "JSON round trip changed a value");
    if bless() {
        std::fs::write(golden_path(), &text).unwrap();
    }
    let stored = load();
    let d = diff(&stored, &fresh);
    assert!(
        d.is_empty(),
        "golden.json disagrees with the native runtime (re-bless with MOGRAPH_BLESS=1 cargo \
         test -p mograph-golden if the change is intended):\n{}",
        d.join("\n")
    );
    // Every query found something: a golden file of empty answers would test nothing.
    for q in &stored.queries {
        match q {
            Query::PoseSearch { answer, .. } => assert!(!answer.matches.is_empty()),
            Query::Completion { answer, .. } | Query::Prediction { answer, .. } => {
                assert!(answer.restored.is_some(), "{}: no path", q.name());
                // The blob keeps rotations, so every path has a rotation answer too.
                assert!(answer.rotated.is_some(), "{}: no rotations", q.name());
            }
        }
    }
    // Both ways of restoring rotations are checked: with the feet locked and without.
    let locks: Vec<bool> = stored
        .queries
        .iter()
        .filter_map(|q| match q {
            Query::Completion { restore, .. } | Query::Prediction { restore, .. } => {
                Some(restore.foot_lock_rotations)
            }
            Query::PoseSearch { .. } => None,
        })
        .collect();
    assert!(locks.contains(&true) && locks.contains(&false), "{locks:?}");
}

/// A rotation answer that differs is reported: the comparison can fail.
#[test]
fn a_changed_rotation_is_a_difference() {
    let stored = load();
    let t = stored.tolerance;
    let changed = |edit: &dyn Fn(&mut Rotated)| {
        let mut g = stored.clone();
        let Some(Query::Completion { answer, .. }) = g.queries.get_mut(2) else {
            panic!("query 2 is a completion")
        };
        edit(answer.rotated.as_mut().expect("rotations"));
        diff(&stored, &g)
    };
    let d = changed(&|r| r.samples[2].rotations[5][1] += 2.0 * t.rotation);
    assert!(d.len() == 1 && d[0].contains("rotated frame"), "{d:?}");
    let d = changed(&|r| r.samples[4].translations[0][2] += 2.0 * t.position);
    assert!(d.len() == 1 && d[0].contains("rotated frame"), "{d:?}");
    assert!(changed(&|r| r.samples[1].rotations[0][0] += 0.5 * t.rotation).is_empty());
}
