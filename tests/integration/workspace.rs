//! Rules of the workspace that the code layout relies on.

use crate::support::repo;

fn members() -> Vec<(String, toml::Value)> {
    let root: toml::Value =
        toml::from_str(&std::fs::read_to_string(repo().join("Cargo.toml")).unwrap()).unwrap();
    root["workspace"]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let dir = m.as_str().unwrap().to_string();
            let manifest = std::fs::read_to_string(repo().join(&dir).join("Cargo.toml")).unwrap();
            (dir, toml::from_str(&manifest).unwrap())
        })
        .collect()
}

#[test]
fn only_the_runtime_depends_on_zenoh_and_ractor() {
    let members = members();
    assert!(members.len() >= 6);
    for (dir, manifest) in &members {
        let deps = manifest
            .get("dependencies")
            .and_then(|d| d.as_table())
            .cloned()
            .unwrap_or_default();
        for plumbing in ["zenoh", "ractor"] {
            assert_eq!(
                deps.contains_key(plumbing),
                dir == "actors/runtime",
                "{dir} and {plumbing}"
            );
        }
    }
}

#[test]
fn packages_are_named_after_their_folder() {
    for (dir, manifest) in members() {
        let name = manifest["package"]["name"].as_str().unwrap().to_string();
        let folder = dir.rsplit('/').next().unwrap();
        assert_eq!(name, format!("aibmi_{folder}"), "{dir}");
    }
}
