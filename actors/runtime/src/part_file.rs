//! Files a restarted actor writes: a new life never truncates what the previous one wrote, it continues
//! in a numbered part file beside it.

use std::path::{Path, PathBuf};

/// The file an actor writes in its `part`th life: `path` itself first, then `<stem>.partN.<ext>`.
pub fn part_path(path: &Path, part: u32) -> PathBuf {
    if part == 0 {
        return path.to_owned();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    match path.extension() {
        Some(ext) => path.with_file_name(format!("{stem}.part{part}.{}", ext.to_string_lossy())),
        None => path.with_file_name(format!("{stem}.part{part}")),
    }
}

/// The newest part of `path` on disk: the highest-numbered `NAME.partN.EXT` beside it (the file of
/// the last life that wrote one), or `path` itself when there is none.
pub fn newest_part(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
        _ => PathBuf::from("."),
    };
    let names: Vec<String> = std::fs::read_dir(&dir)
        .map(|entries| {
            entries
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    // the names part_path gives: STEM.partN.EXT
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let prefix = format!("{stem}.part");
    let suffix = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let part_of = |name: &str| -> Option<u32> {
        let n = name.strip_prefix(&prefix)?.strip_suffix(suffix.as_str())?;
        n.parse().ok().filter(|&k| k > 0)
    };
    names
        .iter()
        .filter_map(|n| part_of(n))
        .max()
        .map_or_else(|| path.to_owned(), |k| part_path(path, k))
}

/// The part number of a restarted actor's next life, from the checkpoint its last life left (a `u32`).
pub fn next_part(checkpoint: Option<crate::Checkpoint>) -> u32 {
    checkpoint
        .and_then(|c| c.downcast_ref::<u32>().copied())
        .map_or(0, |p| p + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_keep_the_extension() {
        let p = Path::new("/x/session.mcap");
        assert_eq!(part_path(p, 0), p);
        assert_eq!(part_path(p, 2), Path::new("/x/session.part2.mcap"));
        assert_eq!(part_path(Path::new("v.rrd"), 1), Path::new("v.part1.rrd"));
        assert_eq!(next_part(None), 0);
        assert_eq!(next_part(Some(std::sync::Arc::new(3u32))), 4);
    }

    #[test]
    fn the_newest_part_is_the_last_one_written() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.trials.jsonl");
        assert_eq!(newest_part(&p), p, "nothing written yet");
        std::fs::write(&p, "0").unwrap();
        assert_eq!(newest_part(&p), p);
        std::fs::write(part_path(&p, 1), "1").unwrap();
        std::fs::write(part_path(&p, 3), "3").unwrap();
        assert_eq!(newest_part(&p), dir.path().join("b.trials.part3.jsonl"));
    }
}
