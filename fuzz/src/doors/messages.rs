//! The message decoder: every kind, through `Message::validate`, as each subscriber decodes what
//! arrives on the wire. Seeds: the golden bytes of every kind (`proto/tests/codec.rs`).

use crate::{Door, fuzz_door};

const MESSAGES: Door = Door::new("messages");

fn promise(door: &Door, input: &[u8]) {
    // an accepted message has passed its kind's validate(); a refused one is a typed error
    let _ = door.open(input, aibmi_proto::decode_any);
}

fuzz_door!(MESSAGES, messages, messages_mutated, promise);
