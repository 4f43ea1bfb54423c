//! Files between hosts over Zenoh, with no shared file system: a host serves a folder on a key prefix, and
//! another fetches a file by its path under that folder and checks it against the SHA-256 it was told.

use std::path::{Component, Path, PathBuf};
use std::time::Duration;

use sha2::{Digest, Sha256};
use zenoh::Wait;

use crate::RuntimeError;

/// The SHA-256 of `bytes`, as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A folder being served; dropping it stops serving.
pub struct FileServer {
    _queryable: zenoh::query::Queryable<()>,
}

/// `rel` as a path inside a served folder: relative, with no `..` or root, or `None`.
fn inside(rel: &str) -> Option<PathBuf> {
    let path = Path::new(rel);
    path.components()
        .all(|c| matches!(c, Component::Normal(_)))
        .then(|| path.to_path_buf())
        .filter(|p| !p.as_os_str().is_empty())
}

/// Serves the files under `root` on `prefix/<path>`: a query for `prefix/day1/d1.mcap` is answered with
/// the bytes of `root/day1/d1.mcap`, or an error reply in words. Paths that leave `root` are refused.
pub async fn serve_files(
    session: &zenoh::Session,
    prefix: &str,
    root: PathBuf,
) -> Result<FileServer, RuntimeError> {
    let head = format!("{prefix}/");
    let queryable = session
        .declare_queryable(format!("{prefix}/**"))
        .callback(move |query| {
            let key = query.key_expr().as_str().to_owned();
            let rel = key.strip_prefix(&head).unwrap_or_default();
            let answer = match inside(rel) {
                None => Err(format!("{rel}: not a path inside the served folder")),
                Some(p) => {
                    let path = root.join(p);
                    std::fs::read(&path).map_err(|e| {
                        format!("{}: {}", path.display(), aibmi_proto::io_in_words(&e))
                    })
                }
            };
            let sent = match answer {
                Ok(bytes) => query.reply(key.clone(), bytes).wait(),
                Err(why) => query.reply_err(why).wait(),
            };
            if let Err(e) = sent {
                tracing::warn!(key = %key, "a file reply was not sent: {e}");
            }
        })
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("serving {prefix}: {e}")))?;
    Ok(FileServer {
        _queryable: queryable,
    })
}

/// Why a file could not be fetched.
#[derive(Debug, thiserror::Error)]
pub enum TransferError {
    /// Nobody answered for the file within the time allowed.
    #[error("{key}: no host answered within {timeout_s} s")]
    NoAnswer {
        /// The file's key.
        key: String,
        /// The time allowed.
        timeout_s: f64,
    },
    /// The serving host answered with an error.
    #[error("{key}: {reason}")]
    Refused {
        /// The file's key.
        key: String,
        /// The host's reason.
        reason: String,
    },
    /// The bytes that arrived are not the file that was announced.
    #[error(
        "{key}: SHA-256 {got}, expected {expected}: the file changed or was damaged on the way"
    )]
    Mismatch {
        /// The file's key.
        key: String,
        /// The hash of what arrived.
        got: String,
        /// The hash announced.
        expected: String,
    },
    /// Zenoh refused the query.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
}

/// Fetches `prefix/<rel>` and checks it against `sha256` (lowercase hex); the file's bytes.
pub async fn fetch_file(
    session: &zenoh::Session,
    prefix: &str,
    rel: &str,
    sha256: &str,
    timeout: Duration,
) -> Result<Vec<u8>, TransferError> {
    let key = format!("{prefix}/{rel}");
    let replies = session
        .get(&key)
        .timeout(timeout)
        .await
        .map_err(|e| RuntimeError::Zenoh(format!("asking for {key}: {e}")))?;
    let mut refused = None;
    while let Ok(reply) = replies.recv_async().await {
        match reply.result() {
            Ok(sample) => {
                let bytes = sample.payload().to_bytes().into_owned();
                let got = sha256_hex(&bytes);
                if got != sha256 {
                    return Err(TransferError::Mismatch {
                        key,
                        got,
                        expected: sha256.to_owned(),
                    });
                }
                return Ok(bytes);
            }
            Err(e) => {
                refused = Some(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned());
            }
        }
    }
    Err(match refused {
        Some(reason) => TransferError::Refused { key, reason },
        None => TransferError::NoAnswer {
            key,
            timeout_s: timeout.as_secs_f64(),
        },
    })
}

/// Fetches the file and writes it to `dest` (its folder made if needed).
pub async fn fetch_file_to(
    session: &zenoh::Session,
    prefix: &str,
    rel: &str,
    sha256: &str,
    timeout: Duration,
    dest: &Path,
) -> Result<(), TransferError> {
    let bytes = fetch_file(session, prefix, rel, sha256, timeout).await?;
    let write = || -> std::io::Result<()> {
        if let Some(dir) = dest.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(dest, &bytes)
    };
    write().map_err(|e| TransferError::Refused {
        key: format!("{prefix}/{rel}"),
        reason: format!(
            "writing {}: {}",
            dest.display(),
            aibmi_proto::io_in_words(&e)
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ZenohConfig, open_session};

    #[test]
    fn only_plain_relative_paths_are_inside_a_served_folder() {
        assert_eq!(inside("day1/a.mcap"), Some(PathBuf::from("day1/a.mcap")));
        assert_eq!(inside("../etc/passwd"), None);
        assert_eq!(inside("/etc/passwd"), None);
        assert_eq!(inside("day1/../../x"), None);
        assert_eq!(inside(""), None);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_served_file_arrives_checked_and_a_wrong_hash_or_a_missing_file_is_an_error_in_words()
    {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join("decoders/d1")).unwrap();
        let content = b"decoder bytes".to_vec();
        std::fs::write(dir.path().join("decoders/d1/model.onnx"), &content).unwrap();
        let session = open_session(&ZenohConfig::default()).await.unwrap();
        let _server = serve_files(&session, "test-files/decode-pc", dir.path().to_path_buf())
            .await
            .unwrap();
        let wait = Duration::from_secs(5);
        let hash = sha256_hex(&content);
        let got = fetch_file(
            &session,
            "test-files/decode-pc",
            "decoders/d1/model.onnx",
            &hash,
            wait,
        )
        .await
        .unwrap();
        assert_eq!(got, content);
        let wrong = "0".repeat(64);
        let e = fetch_file(
            &session,
            "test-files/decode-pc",
            "decoders/d1/model.onnx",
            &wrong,
            wait,
        )
        .await
        .unwrap_err();
        assert!(matches!(e, TransferError::Mismatch { .. }), "{e}");
        let e = fetch_file(
            &session,
            "test-files/decode-pc",
            "decoders/none.onnx",
            &hash,
            wait,
        )
        .await
        .unwrap_err()
        .to_string();
        assert!(e.contains("no such file"), "{e}");
        let e = fetch_file(
            &session,
            "test-files/nobody",
            "x",
            &hash,
            Duration::from_millis(300),
        )
        .await
        .unwrap_err()
        .to_string();
        assert!(e.contains("no host answered"), "{e}");
    }
}
