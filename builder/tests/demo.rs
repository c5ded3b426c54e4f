//! `mograph demo` end to end: on the bundled data it writes every file it names, and they
//! hold what they should.

use std::process::Command;

#[test]
fn demo_writes_its_results_and_previews() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let run = Command::new(env!("CARGO_BIN_EXE_mograph"))
        .args(["demo", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{run:?}");
    let names = [
        "demo.mgb",
        "completion.json",
        "completion.png",
        "completion.gif",
        "completion.bvh",
        "completion.glb",
        "prediction.json",
        "prediction.png",
        "prediction.gif",
    ];
    for name in names {
        let path = out.join(name);
        assert!(path.is_file(), "{name} missing; stdout:\n{stdout}");
    }
    let results = |name: &str| -> serde_json::Value {
        let text = std::fs::read_to_string(out.join(name)).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["results"].clone()
    };
    let completions = results("completion.json");
    let completions = completions.as_array().unwrap();
    assert!(!completions.is_empty() && !results("prediction.json").as_array().unwrap().is_empty());
    // The animation plays the 4 s completion at 25 GIF frames a second, both ends.
    let frames = completions[0]["frames"].as_array().unwrap().len();
    assert_eq!(frames, 121, "4 s at 30 fps");
    let bytes = std::fs::read(out.join("completion.gif")).unwrap();
    let mut gif = gif::DecodeOptions::new().read_info(&bytes[..]).unwrap();
    let mut count = 0;
    while gif.read_next_frame().unwrap().is_some() {
        count += 1;
    }
    assert_eq!(count, 101);
    for png in ["completion.png", "prediction.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert!(
            bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{png} is not a PNG"
        );
    }

    // The demo's graph, asked for the same completion as BVH, with and without the
    // rotations' foot lock: both play, and the lock changes the legs.
    let take = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/cmu/131_02.bvh");
    let take = take.display();
    // `mograph complete` on the demo's graph between frames 62 and 182 of the take.
    let complete = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_mograph"))
            .args(["complete", "--graph"])
            .arg(out.join("demo.mgb"))
            .args([
                "--from",
                &format!("{take}@62"),
                "--to",
                &format!("{take}@182"),
                "--seconds",
                "4",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let bvh = |name: &str, extra: &[&str]| -> String {
        let path = out.join(name);
        let path_text = path.display().to_string();
        let run = complete(&[&["-k", "1", "--out", &path_text], extra].concat());
        assert!(run.status.success(), "{extra:?}: {run:?}");
        std::fs::read_to_string(path).unwrap()
    };
    // Without --out the results are summarized and nothing is written.
    let before = std::fs::read_dir(&out).unwrap().count();
    let run = complete(&["-k", "2"]);
    let said = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{run:?}");
    assert!(
        said.contains("result 1: cost ") && said.contains("nothing written"),
        "{said}"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), before);
    // glTF: one binary file per result, the best at the name given.
    let glb = out.join("c.glb").display().to_string();
    let run = complete(&["-k", "2", "--out", &glb]);
    assert!(run.status.success(), "{run:?}");
    for name in ["c.glb", "c-2.glb"] {
        let bytes = std::fs::read(out.join(name)).unwrap();
        assert!(bytes.starts_with(b"glTF"), "{name} is not binary glTF");
    }
    let plain = bvh("plain.bvh", &[]);
    let locked = bvh("locked.bvh", &["--lock-rotations"]);
    assert!(plain.starts_with("HIERARCHY") && locked.starts_with("HIERARCHY"));
    assert_ne!(plain, locked, "the lock did not move a leg");
    let both = Command::new(env!("CARGO_BIN_EXE_mograph"))
        .args([
            "complete", "--graph", "x.mgb", "--from", "a@1", "--to", "b@2",
        ])
        .args([
            "--seconds",
            "1",
            "--out",
            "x.bvh",
            "--lock-rotations",
            "--no-foot-lock",
        ])
        .output()
        .unwrap();
    assert!(
        !both.status.success(),
        "--lock-rotations needs the foot lock"
    );
}
