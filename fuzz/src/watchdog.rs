//! The hang watch: one thread that aborts the process when an input has been opening for longer than
//! its door allows, after saving the input. A hung parser must fail the suite, not hang it.

use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

struct Watched {
    id: u64,
    door: &'static str,
    input: Arc<[u8]>,
    since: Instant,
    limit: Duration,
}

static WATCHED: Mutex<Vec<Watched>> = Mutex::new(Vec::new());
static STARTED: OnceLock<()> = OnceLock::new();

/// Watches one input until the guard drops.
pub fn watch(door: &'static str, input: Arc<[u8]>, limit: Duration) -> Guard {
    STARTED.get_or_init(|| {
        std::thread::Builder::new()
            .name("fuzz-watchdog".into())
            .spawn(patrol)
            .expect("the watchdog thread");
    });
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let id = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    if let Ok(mut w) = WATCHED.lock() {
        w.push(Watched {
            id,
            door,
            input,
            since: Instant::now(),
            limit,
        });
    }
    Guard(id)
}

/// Ends the watch of one input when dropped.
pub struct Guard(u64);

impl Drop for Guard {
    fn drop(&mut self) {
        if let Ok(mut w) = WATCHED.lock() {
            w.retain(|x| x.id != self.0);
        }
    }
}

fn patrol() {
    loop {
        std::thread::sleep(Duration::from_millis(250));
        let Ok(w) = WATCHED.lock() else { continue };
        if let Some(hung) = w.iter().find(|x| x.since.elapsed() > x.limit) {
            crate::saved::save(
                hung.door,
                &hung.input,
                &format!("an input hung for more than {:?}", hung.limit),
            );
            std::process::abort();
        }
    }
}
