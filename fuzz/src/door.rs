//! A door: one parser of outside data, and the promise it keeps for any input.
//!
//! The promise: no panic (bolero catches one and reports the input), no hang (the watchdog aborts on
//! an input that runs past ten times the time bound, after saving it), no allocation past the bound
//! (see [`crate::alloc_bound`]), an input opened within the time bound, and either a value or an
//! error in words. A file door also promises that its error names the file.

use crate::{alloc_bound, saved, watchdog};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// One door and its bounds.
#[derive(Debug, Clone, Copy)]
pub struct Door {
    /// Its name: the fuzz target's, and its corpus directory's (`src/doors/__fuzz__/NAME/corpus`).
    pub name: &'static str,
    /// The longest random input bolero makes for it.
    pub max_len: usize,
    /// The most bytes opening one input may hold at once.
    pub alloc_bound: usize,
    /// The longest one input may take to open.
    pub time_bound: Duration,
}

impl Door {
    /// A door with the bounds most parsers keep: inputs up to 64 KiB, 64 MiB held, 5 s.
    pub const fn new(name: &'static str) -> Door {
        Door {
            name,
            max_len: 64 << 10,
            alloc_bound: 64 << 20,
            time_bound: Duration::from_secs(5),
        }
    }

    /// Opens `input` with `open`, keeping the promise: the error in words, or the value.
    pub fn open<T, E: Display>(
        &self,
        input: &[u8],
        open: impl FnOnce(&[u8]) -> Result<T, E>,
    ) -> Result<T, String> {
        // one copy of the input, for the watchdog and the allocator's refusal to save
        let copy: Arc<[u8]> = input.into();
        let _watched = watchdog::watch(self.name, copy.clone(), self.time_bound * 10);
        saved::set_current(self.name, copy);
        let start = Instant::now();
        let result = {
            let _bound = alloc_bound::armed(self.alloc_bound, saved::save_refused);
            open(input)
        };
        let took = start.elapsed();
        assert!(
            took <= self.time_bound,
            "door {}: an input of {} bytes took {took:?} (bound {:?})",
            self.name,
            input.len(),
            self.time_bound
        );
        let result = result.map_err(|e| e.to_string());
        if let Err(e) = &result {
            assert!(
                !e.trim().is_empty(),
                "door {}: an error without words",
                self.name
            );
            show(self.name, e);
        }
        tally(self.name, result.is_ok());
        result
    }

    /// Like [`Door::open`] with `input` written to a file named `file_name` first; an error must name
    /// the file.
    pub fn open_file<T, E: Display>(
        &self,
        input: &[u8],
        file_name: &str,
        open: impl FnOnce(&Path) -> Result<T, E>,
    ) -> Result<T, String> {
        let path = scratch_dir().join(file_name);
        std::fs::write(&path, input).expect("the scratch file");
        let result = self.open(input, |_| open(&path));
        if let Err(e) = &result {
            assert!(
                e.contains(file_name),
                "door {}: the error does not name the file {file_name}: {e}",
                self.name
            );
        }
        result
    }

    /// Prints how many inputs the door opened and refused so far (the fuzz run sums these lines).
    pub fn report(&self) {
        let [opened, refused] = TALLIES
            .lock()
            .map(|t| t.get(self.name).copied().unwrap_or_default())
            .unwrap_or_default();
        // on a line of its own: bolero's status line of a parallel target may be half printed
        println!(
            "\ndoor {}: {} inputs, {opened} opened, {refused} refused",
            self.name,
            opened + refused
        );
    }
}

static TALLIES: Mutex<BTreeMap<&'static str, [u64; 2]>> = Mutex::new(BTreeMap::new());

fn tally(name: &'static str, opened: bool) {
    if let Ok(mut t) = TALLIES.lock() {
        t.entry(name).or_default()[usize::from(!opened)] += 1;
    }
}

/// With `AIBMI_FUZZ_SHOW_ERRORS` set, prints each kind of error once (its first 48 characters with
/// the digits blanked), to read what a lab would be told.
fn show(name: &'static str, error: &str) {
    static SHOW: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    if !*SHOW.get_or_init(|| std::env::var_os("AIBMI_FUZZ_SHOW_ERRORS").is_some()) {
        return;
    }
    static SEEN: Mutex<BTreeSet<(&'static str, String)>> = Mutex::new(BTreeSet::new());
    let shape: String = error
        .chars()
        .filter(|c| !c.is_ascii_digit())
        .take(48)
        .collect();
    if let Ok(mut seen) = SEEN.lock()
        && seen.insert((name, shape))
    {
        println!("door {name} refused: {error}");
    }
}

/// A directory of this thread's own, for the files of file doors.
fn scratch_dir() -> PathBuf {
    thread_local! {
        static DIR: tempfile::TempDir = tempfile::Builder::new()
            .prefix("aibmi-fuzz-")
            .tempdir()
            .expect("a scratch directory");
    }
    DIR.with(|d| d.path().to_owned())
}
