//! The input being opened on each thread, saved to a file when it crashes the process (a refused
//! allocation or a hang), so that it can be replayed and committed as a regression input.

use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::Arc;

/// A door's name and the input it is opening.
type Current = Option<(&'static str, Arc<[u8]>)>;

thread_local! {
    static CURRENT: RefCell<Current> = const { RefCell::new(None) };
}

/// Remembers the input this thread is about to open (the copy the watchdog holds too).
pub fn set_current(door: &'static str, input: Arc<[u8]>) {
    CURRENT.set(Some((door, input)));
}

/// Where a crashing input of `door` is written: `$AIBMI_FUZZ_CRASHES` or the temporary directory.
pub fn crash_path(door: &str, input: &[u8]) -> PathBuf {
    let dir = std::env::var_os("AIBMI_FUZZ_CRASHES")
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("aibmi-fuzz-crashes"));
    let _ = std::fs::create_dir_all(&dir);
    let hash = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    dir.join(format!("{door}-{hash:016x}"))
}

/// Saves `input` of `door` and says why the process is about to stop.
pub fn save(door: &str, input: &[u8], why: &str) {
    let path = crash_path(door, input);
    let written = std::fs::write(&path, input).is_ok();
    // straight to the process's stderr: the test harness's capture dies with the process
    let _ = std::io::Write::write_all(
        &mut std::io::stderr(),
        format!(
            "door {door}: {why}; the input ({} bytes) is {}{}\n",
            input.len(),
            path.display(),
            if written {
                ""
            } else {
                " (could not be written)"
            }
        )
        .as_bytes(),
    );
}

/// The allocator's refusal hook: saves this thread's input before the process aborts.
pub fn save_refused(live: usize) {
    let _ = CURRENT.try_with(|c| {
        if let Ok(c) = c.try_borrow()
            && let Some((door, input)) = c.as_ref()
        {
            save(
                door,
                input,
                &format!("an input held {live} bytes, past its allocation bound"),
            );
        }
    });
}

/// Saves `input` of `door` if the thread panics while the guard lives (a panic in a parser, or a
/// promise broken), so the exact bytes can be committed as a regression input.
pub fn on_panic<'a>(door: &'a str, input: &'a [u8]) -> OnPanic<'a> {
    OnPanic { door, input }
}

/// See [`on_panic`].
pub struct OnPanic<'a> {
    door: &'a str,
    input: &'a [u8],
}

impl Drop for OnPanic<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            save(self.door, self.input, "a panic");
        }
    }
}
