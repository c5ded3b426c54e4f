//! `include/mograph.h` is what cbindgen generates from the crate (bless with
//! `MOGRAPH_BLESS=1 cargo test -p mograph-capi --test header`), and its declarations are
//! the ones its `MOGRAPH_ABI_VERSION` was given to.

/// Fingerprint of the header's declarations (comments and spacing left out) for each
/// `MOGRAPH_ABI_VERSION`. A change to a struct or an export changes it: raise
/// `MOGRAPH_ABI_VERSION` in `src/status.rs` and add the new pair here.
const ABI_FINGERPRINTS: &[(u32, u64)] = &[
    (1, 0x0dd0_785d_f969_a1fb),
    (2, 0xa8f6_dffb_f9ea_2896),
    (3, 0x3649_a674_a580_d0fa),
];

#[test]
fn header_matches_cbindgen_output() {
    let dir = env!("CARGO_MANIFEST_DIR");
    let config = cbindgen::Config::from_file(format!("{dir}/cbindgen.toml")).unwrap();
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen")
        .write(&mut out);
    let path = format!("{dir}/include/mograph.h");
    if std::env::var_os("MOGRAPH_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &out).unwrap();
    }
    let stored = std::fs::read(&path).unwrap_or_default();
    assert!(
        stored == out,
        "capi/include/mograph.h is stale; regenerate with \
         MOGRAPH_BLESS=1 cargo test -p mograph-capi --test header"
    );
}

/// The header without comments, every run of whitespace one space, and the version macro's
/// own line left out (it is what the fingerprint is looked up by).
fn declarations(header: &str) -> String {
    let mut out = String::new();
    let mut rest = header;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("//") {
            rest = r.find('\n').map_or("", |i| &r[i..]);
        } else if let Some(r) = rest.strip_prefix("/*") {
            rest = r.find("*/").map_or("", |i| &r[i + 2..]);
        } else {
            let c = rest.chars().next().unwrap_or(' ');
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out.lines()
        .filter(|l| !l.contains("MOGRAPH_ABI_VERSION"))
        .flat_map(|l| l.split_whitespace())
        .collect::<Vec<_>>()
        .join(" ")
}

/// FNV-1a, 64 bits: stable across Rust versions, unlike `DefaultHasher`.
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn abi_version_names_these_declarations() {
    let header = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/include/mograph.h"))
        .expect("header");
    let version = mograph_capi::MOGRAPH_ABI_VERSION;
    assert!(
        header.contains(&format!("#define MOGRAPH_ABI_VERSION {version}")),
        "the header does not define MOGRAPH_ABI_VERSION {version}: bless it first"
    );
    assert_eq!(mograph_capi::mograph_abi_version(), version);
    let got = fnv1a(&declarations(&header));
    let known = ABI_FINGERPRINTS
        .iter()
        .find(|(v, _)| *v == version)
        .map(|(_, f)| *f);
    assert_eq!(
        known,
        Some(got),
        "the header's declarations have fingerprint {got:#018x}; if a struct or an export \
         changed, raise MOGRAPH_ABI_VERSION in capi/src/status.rs and add ({next}, {got:#018x}) \
         to ABI_FINGERPRINTS in capi/tests/header.rs",
        next = version + 1
    );
    // Every older version's fingerprint must differ from this one: a version may not be
    // reused for other declarations.
    for (v, f) in ABI_FINGERPRINTS {
        if *v != version {
            assert_ne!(*f, got, "ABI version {v} had these declarations already");
        }
    }
}

#[test]
fn declarations_ignore_comments_and_spacing() {
    let a = "/* doc */\nuint32_t f(void); // why\n#define MOGRAPH_ABI_VERSION 3\n";
    let b = "uint32_t   f(void);\n#define MOGRAPH_ABI_VERSION 4\n/* other doc */";
    assert_eq!(declarations(a), declarations(b));
    assert_ne!(declarations(a), declarations("uint32_t f(int x);"));
    assert_eq!(fnv1a(""), 0xcbf2_9ce4_8422_2325);
}
