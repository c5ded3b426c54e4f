//! Atomic file output: write a temporary file next to the target, then rename, so an
//! interrupted run never leaves a half-written file that looks valid.

use anyhow::{bail, Context};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = folder_of(path)?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("cannot write in {}", dir.display()))?;
    // The temporary file is created 0600; the output gets the usual 0644, or keeps the
    // mode of the file it replaces.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path)
            .map(|m| m.permissions().mode() & 0o7777)
            .unwrap_or(0o644);
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    tmp.write_all(bytes)
        .and_then(|_| tmp.as_file().sync_all())
        .with_context(|| format!("cannot write {}", path.display()))?;
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Checks up front, before minutes of work, that [`write`] to `path` can succeed: `path`
/// is not a folder, and its folder exists (it is created, as `write` would) and takes a
/// new file. Leaves no file behind.
pub fn check_writable(path: &Path) -> anyhow::Result<()> {
    if path.is_dir() {
        bail!("{} is a folder; give a file name to write", path.display());
    }
    let dir = folder_of(path)?;
    tempfile::NamedTempFile::new_in(dir)
        .map(drop)
        .with_context(|| format!("cannot write in {}", dir.display()))
}

/// The folder `path` goes in, created if missing; a clear error when a file stands where
/// a folder of the path should be.
fn folder_of(path: &Path) -> anyhow::Result<&Path> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
        bail!(
            "cannot write {}: {} is a file, not a folder",
            path.display(),
            file.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    Ok(dir)
}

#[cfg(test)]
mod checks {
    #[test]
    fn check_writable_refuses_folders_and_files_in_the_way_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let e = super::check_writable(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a folder"), "{e}");
        let file = dir.path().join("notes.txt");
        std::fs::write(&file, b"x").unwrap();
        let e = super::check_writable(&file.join("sub/out.mgb"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("notes.txt is a file, not a folder"), "{e}");
        let e = super::write(&file.join("out.mgb"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file, not a folder"), "{e}");
        // A new folder is made, as `write` would, and holds nothing after the check.
        let fresh = dir.path().join("new/deeper/out.mgb");
        super::check_writable(&fresh).unwrap();
        assert!(!fresh.exists());
        let left = std::fs::read_dir(dir.path().join("new/deeper"))
            .unwrap()
            .count();
        assert_eq!(left, 0);
        // An existing file is fine to replace.
        super::check_writable(&file).unwrap();
        assert_eq!(std::fs::read(&file).unwrap(), b"x");
    }
}

#[cfg(all(test, unix))]
mod tests {
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn output_is_readable_and_keeps_an_existing_mode() {
        let dir = tempfile::tempdir().unwrap();
        let fresh = dir.path().join("fresh.mgb");
        super::write(&fresh, b"abc").unwrap();
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode();
        assert_eq!(mode(&fresh) & 0o777, 0o644);
        let kept = dir.path().join("kept.mgb");
        std::fs::write(&kept, b"old").unwrap();
        std::fs::set_permissions(&kept, std::fs::Permissions::from_mode(0o600)).unwrap();
        super::write(&kept, b"new").unwrap();
        assert_eq!(mode(&kept) & 0o777, 0o600);
        assert_eq!(std::fs::read(&kept).unwrap(), b"new");
    }
}
