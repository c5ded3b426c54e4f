//! Process tests of the `mograph` binary: every subcommand given a missing, unreadable or
//! wrong-kind file exits non-zero with one line on stderr, never a panic or a backtrace;
//! and a failing build leaves an existing output untouched.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mograph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mograph"))
        .args(args)
        // A panic would print its backtrace with this set: the tests would see it.
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("run mograph")
}

/// Asserts a clean failure: non-zero exit, stderr one line starting with `error:`.
#[track_caller]
fn fails_cleanly(args: &[&str]) -> String {
    let out = mograph(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        !out.status.success(),
        "mograph {args:?} succeeded; stderr: {err}"
    );
    assert!(
        out.status.code().is_some_and(|c| c != 101),
        "mograph {args:?} did not exit with an error code ({:?}): {err}",
        out.status
    );
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "mograph {args:?}: want one line on stderr, got:\n{err}"
    );
    assert!(lines[0].starts_with("error: "), "mograph {args:?}: {err}");
    for bad in ["panicked", "backtrace", "RUST_BACKTRACE", "stack"] {
        assert!(!err.contains(bad), "mograph {args:?}: {err}");
    }
    err
}

/// Fixtures: a missing path, a directory where a file belongs (unreadable as a file: the
/// tests run as root in CI, where permission bits do not stop reads), and files of the
/// wrong kind.
struct Files {
    _dir: tempfile::TempDir,
    root: PathBuf,
}

impl Files {
    fn new() -> Files {
        let dir = tempfile::tempdir().expect("tempdir");
        let root = dir.path().to_path_buf();
        std::fs::create_dir(root.join("a_dir")).unwrap();
        std::fs::create_dir(root.join("empty_dir")).unwrap();
        std::fs::write(root.join("notes.txt"), "not motion, not a blob\n").unwrap();
        std::fs::write(root.join("empty.mgb"), b"").unwrap();
        std::fs::write(root.join("graph.mgb"), mograph::blob::tiny_example()).unwrap();
        let mut cut = mograph::blob::tiny_example();
        cut.truncate(cut.len() / 2);
        std::fs::write(root.join("cut.mgb"), cut).unwrap();
        std::fs::write(
            root.join("take.bvh"),
            std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cmu/02_01.bvh"))
                .unwrap(),
        )
        .unwrap();
        std::fs::write(root.join("result.json"), "{\"results\": 7}").unwrap();
        Files { _dir: dir, root }
    }
    fn p(&self, name: &str) -> String {
        self.root.join(name).display().to_string()
    }
    /// `name@frame`, the pose-reference syntax.
    fn at(&self, name: &str, frame: usize) -> String {
        format!("{}@{frame}", self.p(name))
    }
}

#[test]
fn inspect_bad_files() {
    let f = Files::new();
    for g in [
        "missing.mgb",
        "a_dir",
        "notes.txt",
        "empty.mgb",
        "cut.mgb",
        "take.bvh",
    ] {
        fails_cleanly(&["inspect", &f.p(g)]);
    }
    let e = fails_cleanly(&["inspect", &f.p("missing.mgb")]);
    assert!(e.contains("missing.mgb"), "{e}");
}

#[test]
fn build_bad_inputs() {
    let f = Files::new();
    let out = f.p("out.mgb");
    for input in [
        "missing.bvh",
        "a_dir",
        "empty_dir",
        "notes.txt",
        "graph.mgb",
    ] {
        fails_cleanly(&["build", &f.p(input), "--out", &out]);
    }
    // Output into a path whose parent is a file.
    fails_cleanly(&["build", &f.p("take.bvh"), "--out", &f.p("notes.txt/x.mgb")]);
    assert!(!Path::new(&out).exists(), "a failed build wrote {out}");
}

#[test]
fn joint_map_bad_inputs() {
    let f = Files::new();
    for input in [
        "missing.bvh",
        "a_dir",
        "notes.txt",
        "graph.mgb",
        "empty.mgb",
    ] {
        fails_cleanly(&["joint-map", &f.p(input)]);
    }
    // A draft into a path whose parent is a file.
    fails_cleanly(&[
        "joint-map",
        &f.p("take.bvh"),
        "--out",
        &f.p("notes.txt/rig.map"),
    ]);
    // A map file that is not one, and one that is missing.
    for map in ["notes.txt", "missing.map", "a_dir"] {
        fails_cleanly(&["build", &f.p("take.bvh"), "--joint-map", &f.p(map)]);
    }
}

#[test]
fn queries_with_bad_graphs_and_poses() {
    let f = Files::new();
    let pose = f.at("take.bvh", 10);
    let out = f.p("res.json");
    for g in ["missing.mgb", "a_dir", "notes.txt", "cut.mgb", "take.bvh"] {
        let g = f.p(g);
        fails_cleanly(&["search", "--graph", &g, "--pose", &pose]);
        fails_cleanly(&[
            "complete",
            "--graph",
            &g,
            "--from",
            &pose,
            "--to",
            &pose,
            "--seconds",
            "2",
            "--out",
            &out,
        ]);
        fails_cleanly(&[
            "predict",
            "--graph",
            &g,
            "--history",
            &pose,
            "--seconds",
            "1",
            "--out",
            &out,
        ]);
    }
    // A valid graph (3 joints) with poses that are missing, unreadable, the wrong kind or
    // past the end of their take.
    let g = f.p("graph.mgb");
    for p in [
        f.at("missing.bvh", 0),
        f.at("a_dir", 0),
        f.at("notes.txt", 0),
        f.at("graph.mgb", 0),
        f.at("take.bvh", 1_000_000),
        f.at("take.bvh", 10), // a 17-joint canonical pose for a 3-joint graph
    ] {
        fails_cleanly(&["search", "--graph", &g, "--pose", &p]);
        fails_cleanly(&[
            "complete",
            "--graph",
            &g,
            "--from",
            &p,
            "--to",
            &p,
            "--seconds",
            "2",
            "--out",
            &out,
        ]);
        fails_cleanly(&[
            "predict",
            "--graph",
            &g,
            "--history",
            &p,
            "--seconds",
            "1",
            "--out",
            &out,
        ]);
    }
    assert!(!Path::new(&out).exists());
    // An output the command cannot write is refused before the poses are even read
    // (these are the 17-joint poses the 3-joint graph refuses above).
    let pose = f.at("take.bvh", 10);
    for (cmd, pose_flag) in [("complete", "--from"), ("predict", "--history")] {
        let mut args = vec![cmd, "--graph", &g, pose_flag, &pose, "--seconds", "1"];
        if cmd == "complete" {
            args.extend(["--to", &pose]);
        }
        let txt = f.p("res.txt");
        let e = fails_cleanly(&[&args[..], &["--out", &txt]].concat());
        assert!(e.contains("unknown output format"), "{e}");
    }
    // BVH or glTF from a graph without rotations is refused, naming what is missing.
    let plain = f.p("plain.mgb");
    let take = f.p("take.bvh");
    let built = mograph(&["build", &take, "--no-rotations", "--out", &plain]);
    assert!(built.status.success(), "{built:?}");
    let complete_plain = |extra: &[&str]| {
        let args = [
            "complete", "--graph", &plain, "--from", &pose, "--to", &pose,
        ];
        fails_cleanly(&[&args[..], extra].concat())
    };
    for out in ["res.bvh", "res.glb"] {
        let e = complete_plain(&["--seconds", "1", "--out", &f.p(out)]);
        assert!(e.contains("need joint rotations"), "{e}");
    }
    // 600 s at this take's 120 fps is one frame past the completion's limit: said so.
    let e = complete_plain(&["--seconds", "600"]);
    assert!(e.contains("72001 frames at 120 fps"), "{e}");
    // `search -k`: out of range is refused by name; more than the hashed search's 512
    // re-ranked candidates works (it re-ranks as many as it returns).
    for k in ["0", "5000"] {
        let e = fails_cleanly(&["search", "--graph", &plain, "--pose", &pose, "-k", k]);
        assert!(e.contains("-k must be 1..=1024"), "{e}");
    }
    let json = mograph(&["inspect", &plain, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert!(json["clusters"].as_u64() > Some(0), "{json}");
    let frames = json["frames"].as_u64().unwrap() as usize;
    let run = mograph(&["search", "--graph", &plain, "--pose", &pose, "-k", "600"]);
    assert!(run.status.success(), "{run:?}");
    let rows = String::from_utf8_lossy(&run.stdout).lines().count() - 1;
    assert_eq!(rows, frames.min(600));
}

#[test]
fn eval_bad_splits_and_lengths() {
    let f = Files::new();
    let (a, b) = (f.p("take.bvh"), f.p("moved.bvh"));
    // A test take that is also trained on is refused: the tables must be held out.
    let e = fails_cleanly(&["eval", "prediction", "--train", &a, "--test", &a]);
    assert!(e.contains("in both the train and the test part"), "{e}");
    for s in ["0", "5,-1", "nan", "601", "5,0"] {
        let e = fails_cleanly(&[
            "eval",
            "completion",
            "--train",
            &a,
            "--test",
            &b,
            "--seconds",
            s,
        ]);
        assert!(e.contains("must be in (0, 600]"), "--seconds {s}: {e}");
    }
    // Counts and rates that mean nothing at 0, refused by name before any work
    // (`pose-search --queries 0` used to time empty passes forever).
    for (kind, flag, value) in [
        ("pose-search", "--queries", "0"),
        ("prediction", "--samples", "0"),
        ("prediction", "--train-stride", "0"),
        ("completion", "--gap-stride", "0"),
        ("completion", "--fps", "0"),
        ("pose-search", "--threshold", "0"),
    ] {
        let e = fails_cleanly(&["eval", kind, "--train", &a, "--test", &b, flag, value]);
        assert!(e.contains(flag), "{kind} {flag} {value}: {e}");
    }
}

/// Bad bench arguments are refused by name before any graph is built (they used to
/// fail minutes into a run, or print NaN).
#[test]
fn bench_bad_arguments_fail_first() {
    let f = Files::new();
    let take = f.p("take.bvh");
    for (args, says) in [
        (&["--fractions", "0"][..], "--fractions"),
        (&["--fractions", "0.5,2"][..], "--fractions"),
        (&["--sweep", "0:0"][..], "--sweep"),
        (&["--sweep", "abc"][..], "--sweep"),
        (&["--jumps", "99"][..], "--jumps"),
        (&["--queries", "0"][..], "--queries"),
        (&["--seconds", "0"][..], "--seconds"),
        (&["--holdout", "1"][..], "--holdout"),
    ] {
        let e = fails_cleanly(&[&["bench", take.as_str()][..], args].concat());
        assert!(e.contains(says), "{args:?}: {e}");
    }
}

/// `bench --graph` takes every input as a query take: a graph built from one of them (or
/// at another rate) is refused, not benchmarked on its own frames.
#[test]
fn bench_refuses_a_graph_holding_its_query_takes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let golden = root.join("tests/golden/cmu30.mgb").display().to_string();
    let take = root.join("data/cmu/131_02.bvh").display().to_string();
    let e = fails_cleanly(&["bench", &take, "--graph", &golden, "--fps", "30"]);
    assert!(e.contains("131_02.bvh is in the graph"), "{e}");
    // Without --fps the takes are read at the graph's rate; another rate is refused.
    let e = fails_cleanly(&["bench", &take, "--graph", &golden]);
    assert!(e.contains("131_02.bvh is in the graph"), "{e}");
    let e = fails_cleanly(&["bench", &take, "--graph", &golden, "--fps", "60"]);
    assert!(e.contains("30 fps graph"), "{e}");
}

#[test]
fn render_bad_inputs() {
    let f = Files::new();
    let png = f.p("strip.png");
    for input in [
        "missing.json",
        "a_dir",
        "notes.txt",
        "graph.mgb",
        "take.bvh",
        "result.json",
    ] {
        fails_cleanly(&["render", &f.p(input), "--out", &png]);
    }
    assert!(!Path::new(&png).exists());
}

/// A result file of one 3-frame result on a two-joint skeleton, with or without `fps`.
fn small_result(fps: bool) -> String {
    let frame = "[[0, 1, 0], [0, 0.1, 0.2]]";
    let fps = if fps { "\"fps\": 30.0, " } else { "" };
    format!(
        "{{{fps}\"parents\": [-1, 0], \"results\": [{{\"cost\": 0.5, \"jumps\": 1, \
         \"frames\": [{frame}, {frame}, {frame}]}}]}}"
    )
}

#[test]
fn render_writes_a_filmstrip_or_an_animation_and_nothing_else() {
    let f = Files::new();
    let with = f.p("with_fps.json");
    let without = f.p("without_fps.json");
    std::fs::write(&with, small_result(true)).unwrap();
    std::fs::write(&without, small_result(false)).unwrap();
    for ext in ["png", "gif"] {
        let out = f.p(&format!("preview.{ext}"));
        let run = mograph(&["render", &with, "--out", &out]);
        assert!(run.status.success(), "{ext}: {run:?}");
        assert!(std::fs::metadata(&out).unwrap().len() > 0);
    }
    let gif = std::fs::read(f.p("preview.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"), "not a GIF");
    // Other picture types, and an animation with no frame rate to play at.
    let err = fails_cleanly(&["render", &with, "--out", &f.p("preview.jpg")]);
    assert!(err.contains(".png") && err.contains(".gif"), "{err}");
    let err = fails_cleanly(&["render", &without, "--out", &f.p("still.gif")]);
    assert!(err.contains("fps"), "{err}");
    assert!(!Path::new(&f.p("preview.jpg")).exists());
    assert!(!Path::new(&f.p("still.gif")).exists());
}

/// An output that cannot be written is refused before the work starts: each case below
/// also has inputs that do not exist, so an error about the output shows the check ran
/// first (`build --out a_dir` used to read and build everything, then fail to write).
#[test]
fn unwritable_outputs_are_refused_before_any_work() {
    let f = Files::new();
    let (folder, under_file) = (f.p("a_dir"), f.p("notes.txt/sub/out.mgb"));
    let missing = f.p("missing.bvh");
    for (args, says) in [
        (vec!["build", &missing, "--out", &folder], "is a folder"),
        (
            vec!["build", &missing, "--out", &under_file],
            "is a file, not a folder",
        ),
        (
            vec![
                "build",
                &missing,
                "--out",
                &f.p("o.mgb"),
                "--save-transition-net",
                &folder,
            ],
            "is a folder",
        ),
        (
            vec!["demo", "--out", &f.p("notes.txt")],
            "is a file, not a folder",
        ),
        (
            vec![
                "eval",
                "prediction",
                "--train",
                &missing,
                "--test",
                &missing,
                "--json",
                &folder,
            ],
            "is a folder",
        ),
        (
            vec![
                "eval",
                "completion",
                "--train",
                &missing,
                "--test",
                &missing,
                "--plots",
                &under_file,
            ],
            "is a file, not a folder",
        ),
    ] {
        let e = fails_cleanly(&args);
        assert!(e.contains(says), "{args:?}: {e}");
    }
    let pose = f.at("take.bvh", 10);
    let e = fails_cleanly(&[
        "predict",
        "--graph",
        &f.p("graph.mgb"),
        "--history",
        &pose,
        "--seconds",
        "1",
        "--out",
        &f.p("notes.txt/r.json"),
    ]);
    assert!(e.contains("is a file, not a folder"), "{e}");
    assert_eq!(std::fs::read_dir(f.p("a_dir")).unwrap().count(), 0);
}

#[test]
fn demo_bad_data_folders() {
    let f = Files::new();
    let out = f.p("demo_out");
    for data in ["missing_dir", "notes.txt", "empty_dir"] {
        fails_cleanly(&["demo", "--data", &f.p(data), "--out", &out]);
    }
}

/// A reader that stops early (`mograph inspect g.mgb | head -1`) is not a crash: the read
/// end is closed before mograph writes anything, so its first line meets a broken pipe.
#[test]
fn a_closed_stdout_is_a_quiet_exit() {
    let f = Files::new();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mograph"))
        .args(["inspect", &f.p("graph.mgb")])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run mograph");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for mograph");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(err.is_empty(), "stderr: {err}");
}

#[test]
fn usage_errors_are_not_crashes() {
    // clap's own messages span several lines; they must still be errors, not panics.
    for args in [
        &["search", "--graph", "x.mgb", "--pose", "no-frame-number"][..],
        &["frobnicate"][..],
        &["complete", "--graph", "x.mgb"][..],
    ] {
        let out = mograph(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

#[test]
fn a_failing_build_leaves_the_existing_output_alone() {
    let f = Files::new();
    let out = f.root.join("keep.mgb");
    let good = mograph::blob::tiny_example();
    std::fs::write(&out, &good).unwrap();
    // A real take plus a broken one: the build reads the good take, then fails.
    let broken = f.root.join("broken.bvh");
    let text = std::fs::read_to_string(f.root.join("take.bvh")).unwrap();
    std::fs::write(&broken, &text[..text.len() / 2]).unwrap();
    let out_s = out.display().to_string();
    fails_cleanly(&[
        "build",
        &f.p("take.bvh"),
        &broken.display().to_string(),
        "--out",
        &out_s,
    ]);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        good,
        "the old blob was changed"
    );
    // And no temporary file is left next to it.
    let left: Vec<_> = std::fs::read_dir(&f.root)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn restore_flags_reach_the_runtime_and_bad_values_fail_cleanly() {
    let f = Files::new();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cmu");
    let g = f.p("cmu.mgb");
    let build = mograph(&[
        "build",
        &data.display().to_string(),
        "--fps",
        "15",
        "--clusters",
        "8",
        "--code-bits",
        "16",
        "--out",
        &g,
    ]);
    assert!(build.status.success(), "{build:?}");
    let take = data.join("05_06.bvh").display().to_string();
    let (from, to) = (format!("{take}@10"), format!("{take}@100"));
    let out = f.p("res.csv");
    // The argument list of a completion (5 s, one result) or a prediction (1 s) on it.
    let query = |kind: &str, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<&str> = match kind {
            "complete" => vec![
                "complete",
                "--graph",
                &g,
                "--from",
                &from,
                "--to",
                &to,
                "--seconds",
                "5",
                "-k",
                "1",
            ],
            _ => vec![
                "predict",
                "--graph",
                &g,
                "--history",
                &from,
                "--seconds",
                "1",
            ],
        };
        a.extend_from_slice(&["--out", &out]);
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect()
    };
    let complete = |extra: &[&str]| -> Output {
        let _ = std::fs::remove_file(&out);
        mograph(&strs(&query("complete", extra)))
    };
    assert!(complete(&[]).status.success());
    let plain = std::fs::read(&out).unwrap();
    // Every lock flag changes this completion's feet (a path with no jump, so the
    // transition is not tried), so each one reaches the restore.
    for flag in [
        &["--no-foot-lock"][..],
        &["--contact-height", "0"],
        &["--contact-speed", "0.05"],
        &["--lock-blend", "2"],
        &["--lock-radius", "0"],
        &["--knee-rate", "0.01"],
    ] {
        let run = complete(flag);
        assert!(run.status.success(), "{flag:?}: {run:?}");
        let changed = std::fs::read(&out).unwrap() != plain;
        assert!(changed, "{flag:?} changed nothing");
    }
    // `inf` is no knee limit, a valid value.
    assert!(complete(&["--knee-rate", "inf"]).status.success());
    std::fs::remove_file(&out).unwrap();
    // The JSON records the options each answer was found and restored with.
    let json = f.p("res.json");
    let recorded = |kind: &str, extra: &[&str]| -> serde_json::Value {
        let mut args = query(kind, extra);
        let at = args.iter().position(|a| a == "--out").unwrap();
        args[at + 1] = json.clone();
        let run = mograph(&strs(&args));
        assert!(run.status.success(), "{kind} {extra:?}: {run:?}");
        let text = std::fs::read_to_string(&json).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["query"].clone()
    };
    let q = recorded(
        "complete",
        &["--place-end", "--slide-weight", "0.25", "--exact"],
    );
    assert_eq!(q["options"]["placement_weight"], 2.0, "{q}");
    assert_eq!(q["options"]["slide_weight"], 0.25, "{q}");
    assert_eq!(q["options"]["search"]["kind"], "exact", "{q}");
    assert_eq!(q["restore"]["place_end"], true, "{q}");
    assert_eq!(q["restore"]["foot_lock"], true, "{q}");
    let q = recorded("complete", &["--no-foot-lock", "--knee-rate", "inf"]);
    assert_eq!(q["options"]["placement_weight"], 0.0, "{q}");
    assert_eq!(q["options"]["search"]["kind"], "hashed", "{q}");
    assert_eq!(q["restore"]["place_end"], false, "{q}");
    assert_eq!(q["restore"]["foot_lock"], false, "{q}");
    assert!(q["restore"]["knee_rate"].is_null(), "infinity is null: {q}");
    // Frame 10 has only 11 frames up to it: the record says 11 were observed, not 20.
    let q = recorded("predict", &["--observed", "20"]);
    assert_eq!(q["options"]["observed"], 11, "{q}");
    let q = recorded("predict", &["--observed", "4", "--jumps", "2"]);
    assert_eq!(q["kind"], "predict", "{q}");
    assert_eq!(q["options"]["observed"], 4, "{q}");
    assert_eq!(q["options"]["max_jumps"], 2, "{q}");
    assert_eq!(q["restore"]["knee_rate"], 2.0, "{q}");
    assert_eq!(q["options"]["spread_pool"], 8, "the runtime's default: {q}");
    assert_eq!(
        q["options"]["max_overlap"], 0.5,
        "the runtime's default: {q}"
    );
    let q = recorded("predict", &["--spread-pool", "0", "--max-overlap", "0.25"]);
    assert_eq!(q["options"]["spread_pool"], 0, "{q}");
    assert_eq!(q["options"]["max_overlap"], 0.25, "{q}");
    for bad in [&["--max-overlap", "1.5"][..], &["--max-overlap", "-0.1"]] {
        let e = fails_cleanly(&strs(&query("predict", bad)));
        assert!(e.contains("max_overlap must be in [0, 1]"), "{bad:?}: {e}");
        assert!(!Path::new(&out).exists(), "{bad:?} wrote {out}");
    }
    // Values the runtime refuses: one clear line, nothing written. Negative values are
    // taken as values (not as unknown flags), so the message names the option.
    for bad in [
        &["--knee-rate", "0"][..],
        &["--knee-rate", "-inf"],
        &["--knee-rate", "nan"],
        &["--contact-height", "-0.1"],
        &["--contact-speed", "nan"],
        &["--lock-radius", "-1"],
    ] {
        for kind in ["complete", "predict"] {
            let e = fails_cleanly(&strs(&query(kind, bad)));
            assert!(e.contains("bad option"), "{kind} {bad:?}: {e}");
            assert!(!Path::new(&out).exists(), "{kind} {bad:?} wrote {out}");
        }
    }
    // A negative frame count is clap's usage error (exit 2), naming the flag.
    let run = mograph(&strs(&query("predict", &["--lock-blend", "-3"])));
    let e = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{e}");
    assert!(
        e.starts_with("error: invalid value '-3' for '--lock-blend"),
        "{e}"
    );
}

#[test]
fn poses_can_come_from_the_graphs_own_takes() {
    let f = Files::new();
    // A small graph of `inputs` at `out`.
    let build = |inputs: &[String], out: &str| {
        let mut args = vec!["build"];
        args.extend(inputs.iter().map(String::as_str));
        args.extend([
            "--fps",
            "15",
            "--clusters",
            "4",
            "--code-bits",
            "16",
            "--out",
            out,
        ]);
        let built = mograph(&args);
        assert!(built.status.success(), "{built:?}");
    };
    let g = f.p("take.mgb");
    build(&[f.p("take.bvh")], &g);
    // One completion, its poses read from the file and then, with the file gone, from the
    // graph's take of that name (the take's name is the path it was built from).
    let ask = |out: &str| -> serde_json::Value {
        let run = mograph(&[
            "complete",
            "--graph",
            &g,
            "--from",
            &f.at("take.bvh", 5),
            "--to",
            &f.at("take.bvh", 35),
            "--seconds",
            "2",
            "-k",
            "1",
            "--out",
            out,
        ]);
        assert!(run.status.success(), "{run:?}");
        serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
    };
    let from_file = ask(&f.p("file.json"));
    std::fs::rename(f.p("take.bvh"), f.p("moved.bvh")).unwrap();
    let from_graph = ask(&f.p("graph.json"));
    // The largest difference between two nested arrays of numbers.
    fn most_apart(a: &serde_json::Value, b: &serde_json::Value) -> f64 {
        match (a, b) {
            (serde_json::Value::Array(a), serde_json::Value::Array(b)) => {
                assert_eq!(a.len(), b.len());
                a.iter()
                    .zip(b)
                    .map(|(a, b)| most_apart(a, b))
                    .fold(0.0, f64::max)
            }
            _ => (a.as_f64().unwrap() - b.as_f64().unwrap()).abs(),
        }
    }
    // The database frames are the file's, quantized (the pose step is well under 1 mm;
    // rotations to about 0.00015 rad).
    for key in ["start", "end"] {
        let d = most_apart(&from_file["query"][key], &from_graph["query"][key]);
        assert!(d < 1e-3, "{key} pose {d} m from the file's");
    }
    let first = |v: &serde_json::Value| v["results"][0]["rotations"][0].clone();
    let d = most_apart(&first(&from_file), &first(&from_graph));
    assert!(d < 1e-3, "first frame's rotations {d} from the file's");
    // A prediction's history comes from the take too.
    let run = mograph(&[
        "predict",
        "--graph",
        &g,
        "--history",
        &f.at("take.bvh", 20),
        "--seconds",
        "1",
        "-k",
        "2",
    ]);
    assert!(run.status.success(), "{run:?}");
    // `inspect` lists the take by the name a query gives.
    let listed = mograph(&["inspect", &g, "--takes"]);
    let text = String::from_utf8_lossy(&listed.stdout);
    assert!(text.contains(&format!("{}  ", f.p("take.bvh"))), "{text}");
    let json = mograph(&["inspect", &g, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(json["takes"][0]["name"], f.p("take.bvh").as_str(), "{json}");
    // A take's poses are the graph's own, on its own skeleton (3 joints in this one).
    let tiny = f.p("graph.mgb");
    let json = mograph(&["inspect", &tiny, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let name = json["takes"][0]["name"].as_str().unwrap().to_string();
    assert!(!Path::new(&name).exists(), "{name}");
    let run = mograph(&["search", "--graph", &tiny, "--pose", &format!("{name}@5")]);
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{run:?}");
    assert!(said.contains(&format!("{name}@5")), "{said}");
    // A take may be named by its file name or its stem alone, when that is unique: the
    // same search as by its full name.
    let best = |pose: &str| {
        let run = mograph(&["search", "--graph", &g, "--pose", pose, "-k", "1"]);
        assert!(run.status.success(), "{run:?}");
        String::from_utf8_lossy(&run.stdout).into_owned()
    };
    let full = best(&f.at("take.bvh", 12));
    assert_eq!(best("take.bvh@12"), full);
    assert_eq!(best("take@12"), full);
    // Two takes of one stem (the same file in two folders): the short name is refused
    // and the error names both.
    for d in ["a", "b"] {
        std::fs::create_dir_all(f.p(d)).unwrap();
        std::fs::copy(f.p("moved.bvh"), f.p(&format!("{d}/take.bvh"))).unwrap();
    }
    let twice = f.p("twice.mgb");
    build(&[f.p("a/take.bvh"), f.p("b/take.bvh")], &twice);
    let e = fails_cleanly(&["search", "--graph", &twice, "--pose", "take@3"]);
    assert!(
        e.contains("2 of the graph's takes have that name") && e.contains("a/take.bvh"),
        "{e}"
    );
    // Neither a file nor a take, or a frame past the take's end: one clear line each.
    let e = fails_cleanly(&["search", "--graph", &g, "--pose", &f.at("nope.bvh", 3)]);
    assert!(e.contains("no such file, and the graph has no take"), "{e}");
    let e = fails_cleanly(&["search", "--graph", &g, "--pose", &f.at("take.bvh", 100000)]);
    assert!(
        e.contains("frame 100000 asked, the graph's take has"),
        "{e}"
    );
}
