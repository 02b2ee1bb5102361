//! Reading input files with a size limit: a URDF, a scenario or a samples file is text of at
//! most a few megabytes, and `/dev/zero` or a mistyped multi-gigabyte path must fail with a
//! message, not exhaust memory.

use std::io::Read;
use std::path::Path;

/// The largest input file read (64 MiB).
pub const MAX_INPUT_BYTES: u64 = 64 << 20;

/// The file's text, refusing more than `limit` bytes (an `InvalidData` error that gives the
/// limit) and non-UTF-8 content.
pub fn read_text_limited(path: &Path, limit: u64) -> std::io::Result<String> {
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than the {} MiB an input file may have", limit >> 20),
        ));
    }
    String::from_utf8(bytes)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.utf8_error()))
}

/// Creates `dir` and its missing parents. When a file stands where a directory must be, the
/// error says which path is a file ("File exists" or "Not a directory" alone does not).
pub fn create_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        let why = match dir.ancestors().find(|a| a.is_file()) {
            Some(f) if f == dir => "is a file, not a directory".to_string(),
            Some(f) => format!("{} is a file, not a directory", f.display()),
            None => return e,
        };
        std::io::Error::new(e.kind(), why)
    })
}

/// An output folder held by this process while a run, a sweep or an animation writes it
/// ([`lock_dir`]); released when dropped (or when the process ends, however it ends: the
/// lock is the kernel's, so no stale lock is ever left behind).
#[cfg(feature = "scenario")]
#[derive(Debug)]
pub struct DirLock {
    #[cfg(unix)]
    _dir: std::fs::File,
}

/// Creates `dir` if missing and takes an exclusive advisory lock on it (flock(2) on the folder
/// itself, no lock file), so that two `iivs` processes never write one folder at once: a
/// second run would remove the first's files (its temporary trajectory among them) or mix its
/// files with the first's. Refused at once, never waited for, with an error naming the folder.
/// On platforms without flock the folder is not locked.
#[cfg(feature = "scenario")]
pub fn lock_dir(dir: &Path) -> std::io::Result<DirLock> {
    create_dir(dir)?;
    #[cfg(unix)]
    {
        use std::os::unix::io::AsRawFd;
        let file = std::fs::File::open(dir)?;
        // SAFETY: flock on a descriptor this function owns; no memory is passed.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::WouldBlock {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::WouldBlock,
                    "in use by another iivs process (simulate, sweep, sweep-merge or animate) \
                     writing there: wait for it to end or choose another folder",
                ));
            }
            return Err(e);
        }
        Ok(DirLock { _dir: file })
    }
    #[cfg(not(unix))]
    Ok(DirLock {})
}

/// FNV-1a, 64 bits, as 16 hex digits: a fingerprint of the file a run used (not a
/// cryptographic hash).
pub fn fnv1a64(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_and_fingerprints() {
        // FNV-1a's published test vectors.
        assert_eq!(fnv1a64(""), "cbf29ce484222325");
        assert_eq!(fnv1a64("a"), "af63dc4c8601ec8c");
        let dir = std::env::temp_dir().join(format!("iivs-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("big.txt");
        std::fs::write(&p, "x".repeat(2000)).unwrap();
        assert!(read_text_limited(&p, 1000).is_err());
        assert_eq!(read_text_limited(&p, 2000).unwrap().len(), 2000);
        std::fs::remove_dir_all(&dir).unwrap();
        if Path::new("/dev/zero").exists() {
            assert!(read_text_limited(Path::new("/dev/zero"), 1 << 20).is_err());
        }
    }
}
