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
}
