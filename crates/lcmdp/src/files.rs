//! Reading input files safely: only regular files, and only up to a size limit, checked before reading. Every
//! reader of the planner's inputs (DRN models, ESRI ASCII grids, experiment and policy files) goes through
//! [`read_bounded`].
//!
//! ```
//! let err = lcmdp::files::read_bounded(std::path::Path::new("/"), 1 << 20).unwrap_err();
//! assert_eq!(err.to_string(), "is a directory, expected a regular file");
//! ```

use std::io;
use std::path::Path;

/// Kind of a file that is not a regular file, for error messages.
fn file_kind(ft: std::fs::FileType) -> &'static str {
    if ft.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if ft.is_char_device() {
            return "a character device";
        } else if ft.is_block_device() {
            return "a block device";
        } else if ft.is_fifo() {
            return "a fifo";
        } else if ft.is_socket() {
            return "a socket";
        }
    }
    "a special file"
}

/// The regular file at `path`, opened for reading at most `limit` bytes: anything else (a directory, a device,
/// a fifo, a file larger than `limit`) is refused before reading. The reader yields one byte past `limit` for a
/// file that grew since the check, so that a caller that reads to the end can tell ([`read_bounded`] does).
pub fn open_bounded(path: &Path, limit: u64) -> io::Result<io::Take<std::fs::File>> {
    use io::Read as _;
    let invalid = |msg: String| io::Error::new(io::ErrorKind::InvalidInput, msg);
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(invalid(format!("is {}, expected a regular file", file_kind(meta.file_type()))));
    }
    if meta.len() > limit {
        return Err(invalid(format!("the file has {} bytes, more than the limit of {limit} bytes", meta.len())));
    }
    let f = std::fs::File::open(path)?;
    // The open file must still be a regular file (the path may have been swapped since the check).
    let meta = f.metadata()?;
    if !meta.is_file() {
        return Err(invalid(format!("is {}, expected a regular file", file_kind(meta.file_type()))));
    }
    Ok(f.take(limit.saturating_add(1)))
}

/// The bytes of the regular file at `path`, at most `limit` of them: anything else (a directory, a device, a
/// fifo, a file larger than `limit`) is refused before reading (the size is checked again while reading, for
/// files that grow).
pub fn read_bounded(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    use io::Read as _;
    let mut f = open_bounded(path, limit)?;
    let len = f.get_ref().metadata()?.len();
    let mut bytes = Vec::with_capacity(usize::try_from(len.min(limit)).unwrap_or(0));
    f.read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("the file is larger than the limit of {limit} bytes"),
        ));
    }
    Ok(bytes)
}
