//! Errors of the recorder.

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// File system: the file, and what is wrong in words.
    #[error("{path}: {}", aibmi_proto::io_in_words(.cause))]
    Io {
        /// The file.
        path: String,
        /// The cause (said in words by the message, not chained again).
        cause: std::io::Error,
    },
    /// MCAP layer (with its cause: the mcap crate's own message for an I/O error does not say which,
    /// e.g. a full disk).
    #[error("mcap: {}", with_causes(.0))]
    Mcap(#[from] mcap::McapError),
    /// Content that cannot be exported or inspected.
    #[error("{0}")]
    Content(String),
    /// EDF writer.
    #[error("edf: {0}")]
    Edf(String),
}

/// `e` and the chain of its sources, joined by ": ".
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_mcap_write_error_says_what_the_file_system_said() {
        let io = std::io::Error::other("No space left on device (os error 28)");
        let e = RecorderError::from(mcap::McapError::Io(io));
        let text = e.to_string();
        assert!(text.starts_with("mcap: I/O error"), "{text}");
        assert!(
            text.ends_with("No space left on device (os error 28)"),
            "{text}"
        );
    }
}
