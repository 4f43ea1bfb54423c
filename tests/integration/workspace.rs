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

/// A member's `[dependencies]` table (empty when it has none).
fn dependencies(manifest: &toml::Value) -> toml::Table {
    manifest
        .get("dependencies")
        .and_then(|d| d.as_table())
        .cloned()
        .unwrap_or_default()
}

#[test]
fn only_the_runtime_depends_on_zenoh_and_ractor() {
    let members = members();
    assert!(members.len() >= 6);
    for (dir, manifest) in &members {
        let deps = dependencies(manifest);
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
fn only_the_binary_uses_anyhow() {
    for (dir, manifest) in members() {
        let deps = dependencies(&manifest);
        assert_eq!(
            deps.contains_key("anyhow"),
            dir == "deploy",
            "{dir} and anyhow"
        );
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

#[test]
fn the_table_geometry_lives_apart_from_the_arm_driver() {
    for (dir, manifest) in members() {
        let deps = dependencies(&manifest);
        if ["actors/referee", "actors/vision", "viz"].contains(&dir.as_str()) {
            assert!(
                !deps.contains_key("aibmi_arm"),
                "{dir} depends on the arm driver"
            );
            assert!(
                deps.contains_key("aibmi_table"),
                "{dir} takes the table from aibmi_table"
            );
        }
    }
    // the workspace polygon is defined once, in the table crate
    let defined: Vec<_> = members()
        .into_iter()
        .filter(|(dir, _)| {
            walk(&repo().join(dir).join("src")).iter().any(|f| {
                std::fs::read_to_string(f)
                    .unwrap()
                    .contains("pub struct Polygon")
            })
        })
        .map(|(dir, _)| dir)
        .collect();
    assert_eq!(defined, vec!["table".to_string()]);
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            files.push(path);
        }
    }
    files
}
