//! One file written whole: atomically through a temporary beside it, its
//! digest, and why writing failed. Below everything else in the store.

use std::path::Path;

/// Prefix of the temporary files of atomic writes.
pub const TEMP_PREFIX: &str = ".cfp-mc-";

/// Why output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file system operation failed.
    #[error("cannot write {path}")]
    Io {
        /// The file concerned.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A folder cfp-mc would write into is a symbolic link.
    #[error("refusing to write into {path}: it is a symbolic link; cfp-mc writes into no folder through one")]
    Link {
        /// The link.
        path: String,
    },
    /// A folder cfp-mc would write into holds what it did not write.
    #[error("refusing to write into {path}: it holds {what}; choose an empty or new folder")]
    NotOurs {
        /// The folder (or its listing).
        path: String,
        /// What was found.
        what: String,
    },
    /// Arrow or Parquet refused the data.
    #[error("cannot write {path} as Parquet: {message}")]
    Encode {
        /// The file concerned.
        path: String,
        /// The encoder's message.
        message: String,
    },
}

/// Write a file atomically: `fill` writes into a fresh temporary file in
/// `tmp_dir`, created exclusively under a unique hidden name (`O_EXCL`, so a
/// symlink placed there is never written through), which is then synced,
/// renamed to `path` and the folder synced. A reader never sees a partial
/// file, and a failed write (a full disk, say) leaves no temporary behind.
pub fn write_atomic_with(
    path: &std::path::Path,
    tmp_dir: &std::path::Path,
    fill: impl FnOnce(std::fs::File) -> Result<std::fs::File, OutputError>,
) -> Result<(), OutputError> {
    let io = |p: &std::path::Path| {
        let shown = p.display().to_string();
        move |source| OutputError::Io { path: shown, source }
    };
    // Mode 0666 less the umask, as any file a program creates: the
    // temporary's mode survives the rename, and a study on a shared file
    // system is the group's to read when the umask says so.
    use std::os::unix::fs::PermissionsExt;
    let named = tempfile::Builder::new()
        .prefix(TEMP_PREFIX)
        .suffix(".tmp")
        .permissions(std::fs::Permissions::from_mode(0o666))
        .tempfile_in(tmp_dir)
        .map_err(io(path))?;
    let (file, temp) = named.into_parts();
    let file = fill(file)?;
    file.sync_all().map_err(io(path))?;
    drop(file);
    temp.persist(path).map_err(|e| io(path)(e.error))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))?;
    }
    Ok(())
}

/// The xxh3-64 digest of the file at `path`, as 16 hex digits: what the
/// manifest records of each part, checked before a part is kept or read.
pub fn file_digest(path: &std::path::Path) -> std::io::Result<String> {
    use std::io::Read;
    let mut h = twox_hash::XxHash3_64::new();
    let mut f = std::fs::File::open(path)?;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        std::hash::Hasher::write(&mut h, &buf[..n]);
    }
    Ok(format!("{:016x}", std::hash::Hasher::finish(&h)))
}

/// Write `bytes` to `path` atomically, the temporary file beside it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    write_atomic_with(path, dir, |mut f| {
        use std::io::Write;
        f.write_all(bytes).map_err(|source| OutputError::Io { path: path.display().to_string(), source })?;
        Ok(f)
    })
}
