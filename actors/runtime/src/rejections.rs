//! Counting rejected input, per key and reason.

use std::collections::BTreeMap;

/// Totals of rejected messages by `(key, reason)`.
#[derive(Debug, Default, Clone)]
pub struct Rejections {
    counts: BTreeMap<(String, String), u64>,
    dirty: bool,
}

impl Rejections {
    /// Counts one rejection; returns the new total for that key and reason.
    pub fn count(&mut self, key: &str, reason: &str) -> u64 {
        self.dirty = true;
        let n = self
            .counts
            .entry((key.to_owned(), reason.to_owned()))
            .or_insert(0);
        *n += 1;
        *n
    }

    /// True if something was counted since the last [`Rejections::take_report`].
    pub fn is_dirty(&self) -> bool {
        self.dirty
    }

    /// The totals as a report body, clearing the dirty mark.
    pub fn take_report(&mut self, actor: &str) -> aibmi_proto::RejectionReport {
        self.dirty = false;
        aibmi_proto::RejectionReport {
            actor: actor.to_owned(),
            counts: self
                .counts
                .iter()
                .map(|((k, r), n)| (k.clone(), r.clone(), *n))
                .collect(),
        }
    }
}
