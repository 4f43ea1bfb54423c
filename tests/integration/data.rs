//! The data the tests read ships with the repository, intact: every file of a data folder is listed in its
//! `SHA256SUMS` with the right checksum, and every folder says where it comes from and under which licence.

use crate::support::repo;
use sha2::{Digest, Sha256};

#[test]
fn every_shipped_data_file_matches_its_checksum_and_has_a_licence() {
    let root = repo().join("data");
    let mut checked = 0;
    for folder in std::fs::read_dir(&root).unwrap() {
        let folder = folder.unwrap().path();
        if !folder.is_dir() {
            continue;
        }
        for doc in ["README.md", "LICENSE.md", "SHA256SUMS"] {
            assert!(
                folder.join(doc).is_file(),
                "{} lacks {doc}",
                folder.display()
            );
        }
        let sums = std::fs::read_to_string(folder.join("SHA256SUMS")).unwrap();
        let listed: Vec<(&str, &str)> = sums
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split_once("  ").expect("`HASH  NAME` lines"))
            .collect();
        for (hash, name) in &listed {
            let bytes = std::fs::read(folder.join(name)).unwrap();
            let got = format!("{:x}", Sha256::digest(&bytes));
            assert_eq!(
                &got,
                hash,
                "{}/{name} differs from SHA256SUMS",
                folder.display()
            );
            checked += 1;
        }
        for entry in std::fs::read_dir(&folder).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            let doc = ["README.md", "LICENSE.md", "SHA256SUMS"].contains(&name.as_str());
            assert!(
                doc || listed.iter().any(|(_, n)| *n == name),
                "{}/{name} is not in SHA256SUMS",
                folder.display()
            );
        }
    }
    assert!(checked >= 8, "only {checked} data files checked");
}
