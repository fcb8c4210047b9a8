//! Reading an operator's small text files (auth, configuration, parameters) with a bound.

use std::io::Read as _;
use std::path::Path;

/// Why [`read_text_capped`] gave no text.
#[derive(Debug, thiserror::Error)]
pub enum CappedReadError {
    /// The file cannot be opened or read.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The file holds more than the bound.
    #[error("more than {max_bytes} bytes")]
    TooLarge {
        /// The bound.
        max_bytes: u64,
    },
    /// The file is not UTF-8 text.
    #[error("not UTF-8 text (byte {valid_up_to})")]
    NotUtf8 {
        /// Bytes of valid UTF-8 before the first bad one.
        valid_up_to: usize,
    },
}

/// The text of the file at `path`, read to at most `max_bytes` whatever size the file reports:
/// a FIFO or `/dev/zero` reports 0 bytes, and a wrong path (a disk image) would otherwise be
/// read whole.
pub fn read_text_capped(path: &Path, max_bytes: u64) -> Result<String, CappedReadError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(CappedReadError::TooLarge { max_bytes });
    }
    String::from_utf8(bytes).map_err(|e| CappedReadError::NotUtf8 {
        valid_up_to: e.utf8_error().valid_up_to(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_read_to_its_bound() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.toml");
        std::fs::write(&path, "ab").unwrap();
        assert_eq!(read_text_capped(&path, 2).unwrap(), "ab");
        assert!(matches!(
            read_text_capped(&path, 1),
            Err(CappedReadError::TooLarge { max_bytes: 1 })
        ));
        std::fs::write(&path, b"a\xff").unwrap();
        assert!(matches!(
            read_text_capped(&path, 2),
            Err(CappedReadError::NotUtf8 { valid_up_to: 1 })
        ));
        assert!(matches!(
            read_text_capped(&dir.path().join("missing"), 2),
            Err(CappedReadError::Io(_))
        ));
    }
}
