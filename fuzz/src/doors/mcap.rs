//! The MCAP reader: `aibmi record inspect` and reading a recording back (the EDF export, replay).
//! Seeds: a short recording of every kind of message, finished and cut mid-record (a recorder killed).

use crate::{Door, fuzz_door};

const MCAP: Door = Door {
    max_len: 256 << 10,
    ..Door::new("mcap")
};

fn promise(door: &Door, input: &[u8]) {
    let _ = door.open_file(input, "session.mcap", aibmi_recorder::inspect::inspect);
    let _ = door.open_file(input, "session.mcap", |p| {
        aibmi_recorder::reader::read_recording(p, |_| {})
    });
}

fuzz_door!(MCAP, mcap, mcap_mutated, promise);
