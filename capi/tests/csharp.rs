//! Builds the shared library, compiles the C# binding (`capi/csharp/Mograph.cs`) with the
//! golden test program (`tests/csharp/GoldenTest.cs`) using Mono's `mcs`, and runs it
//! under `mono` on the golden queries: it must print PASS. `scripts/setup` installs Mono
//! (Debian's `mono-mcs` and `mono-runtime`).

mod common;

use common::{build_library, flatten, root, run};
use std::process::Command;

#[test]
fn csharp_binding_matches_the_golden_answers() {
    let root = root();
    for tool in ["mcs", "mono"] {
        assert!(
            Command::new(tool).arg("--version").output().is_ok(),
            "`{tool}` is not installed: scripts/setup installs it \
             (apt-get install mono-mcs mono-runtime)"
        );
    }
    let td = build_library();
    let lib_dir = td.join("debug");
    assert!(
        lib_dir.join("libmograph_capi.so").exists(),
        "{} has no libmograph_capi.so",
        lib_dir.display()
    );
    let exe = td.join("GoldenTest.exe");
    run(Command::new("mcs")
        .args(["-warnaserror+", "-nologo", "-target:exe"])
        .arg(format!("-out:{}", exe.display()))
        .arg(root.join("capi/csharp/Mograph.cs"))
        .arg(root.join("capi/tests/csharp/GoldenTest.cs")));

    let g = mograph_golden::load();
    let queries = td.join("golden-queries-cs.txt");
    std::fs::write(&queries, flatten(&g)).unwrap();
    let out = run(Command::new("mono")
        .arg(&exe)
        .arg(mograph_golden::dir().join(&g.blob))
        .arg(&queries)
        .env("LD_LIBRARY_PATH", &lib_dir));
    println!("{out}");
    assert!(out.lines().any(|l| l == "PASS"), "no PASS:\n{out}");
}
