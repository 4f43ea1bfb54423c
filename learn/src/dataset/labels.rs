//! From EDF annotations to classes: a label map (TOML) of file-name pattern + annotation -> class, with a
//! built-in map for the EEG Motor Movement/Imagery Dataset's runs.

use aibmi_decoder::state::Action;
use serde::{Deserialize, Serialize};

/// One rule: files whose name matches `files` (`*` wildcards) map annotation `annotation` to `class`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelRule {
    /// File-name pattern, e.g. `*R04.edf`.
    pub files: String,
    /// Annotation text, e.g. `T1`.
    pub annotation: String,
    /// Class: `left` (left hand), `right` (right hand), `up` (both hands) or `down` (feet).
    pub class: Action,
}

/// A list of rules; the first match wins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct LabelMap {
    /// The rules.
    pub rule: Vec<LabelRule>,
}

/// `*` matches any run of characters; everything else literally (case-insensitive).
pub fn wildcard(pattern: &str, name: &str) -> bool {
    let (p, n) = (pattern.to_ascii_lowercase(), name.to_ascii_lowercase());
    let parts: Vec<&str> = p.split('*').collect();
    if parts.len() == 1 {
        return p == n;
    }
    let mut rest = n.as_str();
    for (i, part) in parts.iter().enumerate() {
        if i == 0 {
            match rest.strip_prefix(part) {
                Some(r) => rest = r,
                None => return false,
            }
        } else if i == parts.len() - 1 {
            return rest.ends_with(part);
        } else {
            match rest.find(part) {
                Some(at) => rest = &rest[at + part.len()..],
                None => return false,
            }
        }
    }
    true
}

impl LabelMap {
    /// EEGMMIDB: runs 3, 4, 7, 8, 11, 12 (fists) T1 left hand, T2 right hand; runs 5, 6, 9, 10, 13, 14
    /// T1 both fists, T2 both feet. T0 (rest) is not a class.
    pub fn eegmmidb() -> LabelMap {
        let mut rule = Vec::new();
        for run in [3, 4, 7, 8, 11, 12] {
            rule.push((run, "T1", Action::Left));
            rule.push((run, "T2", Action::Right));
        }
        for run in [5, 6, 9, 10, 13, 14] {
            rule.push((run, "T1", Action::Up));
            rule.push((run, "T2", Action::Down));
        }
        LabelMap {
            rule: rule
                .into_iter()
                .map(|(run, annotation, class)| LabelRule {
                    files: format!("*R{run:02}.edf"),
                    annotation: annotation.to_string(),
                    class,
                })
                .collect(),
        }
    }

    /// Parses a TOML label map (`[[rule]]` tables with `files`, `annotation`, `class`).
    pub fn from_toml(text: &str) -> Result<LabelMap, crate::LearnError> {
        toml::from_str(text).map_err(|e| crate::LearnError::Config(format!("label map: {e}")))
    }

    /// The class of `annotation` in file `file_name`, if any rule maps it.
    pub fn class_of(&self, file_name: &str, annotation: &str) -> Option<Action> {
        self.rule
            .iter()
            .find(|r| {
                r.annotation.eq_ignore_ascii_case(annotation.trim())
                    && wildcard(&r.files, file_name)
            })
            .map(|r| r.class)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eegmmidb_runs_map_to_the_four_classes() {
        let m = LabelMap::eegmmidb();
        assert_eq!(m.class_of("S001R04.edf", "T1"), Some(Action::Left));
        assert_eq!(m.class_of("S001R08.edf", "T2"), Some(Action::Right));
        assert_eq!(m.class_of("S001R06.edf", "T1"), Some(Action::Up));
        assert_eq!(m.class_of("s001r10.EDF", "T2"), Some(Action::Down));
        assert_eq!(m.class_of("S001R04.edf", "T0"), None);
        assert_eq!(m.class_of("S001R02.edf", "T1"), None);
    }

    #[test]
    fn toml_maps_parse_and_wildcards_match() {
        let m = LabelMap::from_toml(
            "[[rule]]\nfiles = \"sub-*_run-2*.edf\"\nannotation = \"cue_l\"\nclass = \"left\"\n",
        )
        .unwrap();
        assert_eq!(
            m.class_of("sub-07_run-2_eeg.edf", "cue_l"),
            Some(Action::Left)
        );
        assert_eq!(m.class_of("sub-07_run-3_eeg.edf", "cue_l"), None);
        assert!(
            LabelMap::from_toml(
                "[[rule]]\nfiles = \"x\"\nannotation = \"a\"\nclass = \"sideways\"\n"
            )
            .is_err()
        );
    }
}
