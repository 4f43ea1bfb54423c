//! Fuzz targets for every door of outside data: the bytes that come from outside a process (messages,
//! manifests, plans, profiles, calibrations, EDF and MCAP files, ONNX models, trial files) and the
//! promise each parser keeps whatever it is given ([`Door`]).
//!
//! Each door has two bolero targets in `src/doors/`: `NAME` replays the door's committed corpus
//! (`src/doors/__fuzz__/NAME/corpus`, real files and every crash ever found) and then random bytes;
//! `NAME_mutated` edits the corpus files ([`Mutation`]), which reaches the code behind a parser's first
//! checks. Inside `cargo test` each target runs for a second; `scripts/fuzz.sh` runs them for longer.
#![deny(missing_docs)]

pub mod alloc_bound;
pub mod door;
pub mod mutate;
pub mod saved;
pub mod watchdog;

#[cfg(test)]
mod doors;

pub use door::Door;
pub use mutate::{Edit, Mutation, Seeds};

/// The corpus directory of the door named `name`.
pub fn corpus_dir(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("src/doors/__fuzz__")
        .join(name)
        .join("corpus")
}

/// The two fuzz targets of a door: `$raw` (its corpus, then random bytes) and `$mutated` (edits to
/// its corpus files). `$promise` is `fn(&Door, &[u8])`: it opens the input through the door and
/// checks what came out.
#[macro_export]
macro_rules! fuzz_door {
    ($door:expr, $raw:ident, $mutated:ident, $promise:expr) => {
        #[test]
        fn $raw() {
            let door: $crate::Door = $door;
            bolero::check!(name = door.name)
                .with_max_len(door.max_len)
                .for_each(|input: &[u8]| {
                    let _saved = $crate::saved::on_panic(door.name, input);
                    $promise(&door, input)
                });
            door.report();
        }

        #[test]
        fn $mutated() {
            let raw: $crate::Door = $door;
            let seeds = $crate::Seeds::of(&$crate::corpus_dir(raw.name));
            assert!(!seeds.is_empty(), "door {}: no corpus to mutate", raw.name);
            let door = $crate::Door {
                name: Box::leak(format!("{}_mutated", raw.name).into_boxed_str()),
                ..raw
            };
            // shrinking a mutation says nothing: the saved bytes are the regression input
            bolero::check!(name = door.name)
                .with_type::<$crate::Mutation>()
                .with_shrink_time(std::time::Duration::ZERO)
                .for_each(|m: &$crate::Mutation| {
                    let bytes = m.apply(&seeds);
                    let _saved = $crate::saved::on_panic(door.name, &bytes);
                    $promise(&door, &bytes)
                });
            door.report();
        }
    };
}
