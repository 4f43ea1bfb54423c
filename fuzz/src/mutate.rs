//! Structure-aware fuzzing without coverage: a [`Mutation`] (which bolero generates) edits one of a
//! door's seed files, the real files of its corpus. Random bytes rarely pass a parser's first check;
//! a real EDF with one header field rewritten reaches the code behind it.

use bolero::TypeGenerator;
use std::path::Path;

/// The seed files of a door, and the words found in them (for the token edits of text formats).
#[derive(Debug, Default)]
pub struct Seeds {
    files: Vec<Vec<u8>>,
    words: Vec<Vec<u8>>,
}

/// Tokens that break text parsers in interesting ways, added to the words of every door's seeds.
const TOKENS: &[&str] = &[
    "=",
    "\"",
    "'",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    ",",
    ".",
    "-",
    "+",
    "\n",
    "#",
    "\\",
    "\"\"\"",
    "nan",
    "inf",
    "-inf",
    "1e309",
    "-1e309",
    "0",
    "-0",
    "-1",
    "1",
    "0.0",
    "-1.5",
    "18446744073709551616",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "true",
    "false",
    "\u{0}",
    "\u{feff}",
    "é",
];

impl Seeds {
    /// Every file in `dir` (its corpus), in name order.
    pub fn of(dir: &Path) -> Seeds {
        let mut paths: Vec<_> = std::fs::read_dir(dir)
            .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default();
        paths.sort();
        let files: Vec<Vec<u8>> = paths.iter().filter_map(|p| std::fs::read(p).ok()).collect();
        let mut words: Vec<Vec<u8>> = TOKENS.iter().map(|t| t.as_bytes().to_vec()).collect();
        for f in &files {
            for w in f.split(|b| !(b.is_ascii_alphanumeric() || *b == b'_')) {
                if (2..=32).contains(&w.len())
                    && !words.iter().any(|x| x == w)
                    && words.len() < 4096
                {
                    words.push(w.to_vec());
                }
            }
        }
        Seeds { files, words }
    }

    /// True when the door has no seed file.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}

/// Edits to one seed file.
#[derive(Debug, TypeGenerator)]
pub struct Mutation {
    /// Which seed (modulo their number).
    pub seed: u16,
    /// The edits, in order.
    pub edits: Vec<Edit>,
    /// How many of the edits to make (modulo 4, plus 1): most inputs stay close to a seed.
    pub count: u8,
    /// Cut the result to this length (modulo its length + 1): a truncated file.
    pub cut: Option<u32>,
}

/// One edit. Offsets are taken modulo the length of the bytes edited.
#[derive(Debug, TypeGenerator)]
pub enum Edit {
    /// Flip one bit.
    Flip {
        /// Where.
        at: u32,
        /// Which bit (modulo 8).
        bit: u8,
    },
    /// Overwrite one byte.
    Byte {
        /// Where.
        at: u32,
        /// The new byte.
        value: u8,
    },
    /// Overwrite a little-endian integer with an extreme value (lengths, counts, offsets).
    Word {
        /// Where.
        at: u32,
        /// 1, 2, 4 or 8 bytes (modulo 4).
        width: u8,
        /// Which extreme (modulo their number), or `raw`.
        pick: u8,
        /// The value when `pick` names none.
        raw: u64,
    },
    /// Overwrite with a number in ASCII, padded with spaces (EDF's header fields, text formats).
    Number {
        /// Where.
        at: u32,
        /// The field's width (1 to 16).
        width: u8,
        /// The number.
        value: i64,
    },
    /// Insert bytes.
    Insert {
        /// Where.
        at: u32,
        /// What.
        bytes: Vec<u8>,
    },
    /// Remove up to `len` bytes.
    Remove {
        /// Where.
        at: u32,
        /// How many.
        len: u16,
    },
    /// Copy a range of the bytes over another place (a repeated record, a doubled key).
    Copy {
        /// From where.
        from: u32,
        /// To where.
        to: u32,
        /// How many.
        len: u16,
    },
    /// Insert a word of the seeds or a hostile token.
    Token {
        /// Where.
        at: u32,
        /// Which word (modulo their number).
        word: u16,
    },
}

const EXTREMES: [u64; 12] = [
    0,
    1,
    u64::MAX,
    0x7f,
    0x80,
    0xff,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    i64::MAX as u64,
];

fn at(offset: u32, len: usize) -> usize {
    offset as usize % (len + 1)
}

impl Mutation {
    /// The edited seed (empty when the door has no seeds).
    pub fn apply(&self, seeds: &Seeds) -> Vec<u8> {
        let Some(mut b) = (!seeds.is_empty())
            .then(|| seeds.files[self.seed as usize % seeds.files.len()].clone())
        else {
            return Vec::new();
        };
        for e in self.edits.iter().take(usize::from(self.count % 4) + 1) {
            e.apply(&mut b, seeds);
        }
        if let Some(cut) = self.cut {
            b.truncate(at(cut, b.len()));
        }
        b
    }
}

impl Edit {
    fn apply(&self, b: &mut Vec<u8>, seeds: &Seeds) {
        match *self {
            Edit::Flip { at: o, bit } if !b.is_empty() => {
                let i = o as usize % b.len();
                b[i] ^= 1 << (bit % 8);
            }
            Edit::Byte { at: o, value } if !b.is_empty() => {
                let i = o as usize % b.len();
                b[i] = value;
            }
            Edit::Word {
                at: o,
                width,
                pick,
                raw,
            } => {
                let w = 1usize << (width % 4);
                let v = EXTREMES.get(pick as usize).copied().unwrap_or(raw);
                overwrite(b, at(o, b.len()), &v.to_le_bytes()[..w]);
            }
            Edit::Number {
                at: o,
                width,
                value,
            } => {
                let w = usize::from(width % 16) + 1;
                let mut text = format!("{value:<w$}").into_bytes();
                text.truncate(w);
                overwrite(b, at(o, b.len()), &text);
            }
            Edit::Insert { at: o, ref bytes } => {
                let i = at(o, b.len());
                b.splice(i..i, bytes.iter().copied());
            }
            Edit::Remove { at: o, len } => {
                let i = at(o, b.len());
                let end = (i + usize::from(len)).min(b.len());
                b.drain(i..end);
            }
            Edit::Copy { from, to, len } if !b.is_empty() => {
                let f = from as usize % b.len();
                let end = (f + usize::from(len)).min(b.len());
                let piece = b[f..end].to_vec();
                overwrite(b, at(to, b.len()), &piece);
            }
            Edit::Token { at: o, word } => {
                let w = &seeds.words[word as usize % seeds.words.len()];
                let i = at(o, b.len());
                b.splice(i..i, w.iter().copied());
            }
            _ => {}
        }
    }
}

/// Writes `piece` at `i`, growing `b` where it runs past the end.
fn overwrite(b: &mut Vec<u8>, i: usize, piece: &[u8]) {
    let end = i + piece.len();
    if end > b.len() {
        b.resize(end, 0);
    }
    b[i..end].copy_from_slice(piece);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds() -> Seeds {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a"), b"rate_hz = 160\n").unwrap();
        Seeds::of(dir.path())
    }

    #[test]
    fn edits_land_where_they_say() {
        let s = seeds();
        let m = |edits, cut| Mutation {
            seed: 7,
            edits,
            count: 0,
            cut,
        };
        assert_eq!(m(vec![], None).apply(&s), b"rate_hz = 160\n");
        assert_eq!(m(vec![], Some(4)).apply(&s), b"rate");
        let n = m(
            vec![Edit::Number {
                at: 10,
                width: 3,
                value: -1,
            }],
            None,
        );
        assert_eq!(n.apply(&s), b"rate_hz = -1  ");
        let w = m(
            vec![Edit::Word {
                at: 0,
                width: 1,
                pick: 2,
                raw: 0,
            }],
            Some(3),
        );
        assert_eq!(w.apply(&s), [0xff, 0xff, b't']);
        assert!(
            s.words.iter().any(|w| w == b"rate_hz"),
            "words of the seeds are tokens"
        );
    }
}
