//! One module per subcommand.

pub mod analyze;
pub mod bench;
pub mod bench_copilot;
pub mod bench_decoder;
pub mod bench_latency;
pub mod bench_loop;
pub mod chaos;
pub mod dsp;
pub mod eval;
pub mod eval_copilot;
pub mod kf;
pub mod lab;
pub mod lsl;
pub mod record;
pub mod run;
pub mod session;
pub mod train;
pub mod train_copilot;
pub mod vision;
pub mod viz;

/// A file of the repository (`rel` from its root): under the current directory when the command runs
/// from the checkout (the README's commands do), else where this binary was built from.
pub fn repo_file(rel: &str) -> anyhow::Result<std::path::PathBuf> {
    let here = std::path::PathBuf::from(rel);
    if here.is_file() {
        return Ok(here);
    }
    let built = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel);
    if built.is_file() {
        return Ok(built);
    }
    anyhow::bail!("{rel} not found (run from the repository's root)")
}

/// Reads a TOML file into a config type, or its default when no path is given.
pub fn read_toml<T: serde::de::DeserializeOwned + Default>(
    path: Option<&std::path::Path>,
) -> anyhow::Result<T> {
    use anyhow::Context;
    match path {
        Some(p) => toml::from_str(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .with_context(|| format!("parsing {}", p.display())),
        None => Ok(T::default()),
    }
}

/// The label map from a TOML file, or the built-in EEGMMIDB map.
pub fn label_map(path: Option<&std::path::Path>) -> anyhow::Result<aibmi_learn::dataset::LabelMap> {
    use anyhow::Context;
    match path {
        Some(p) => aibmi_learn::dataset::LabelMap::from_toml(
            &std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
        )
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("label map {}", p.display())),
        None => Ok(aibmi_learn::dataset::LabelMap::eegmmidb()),
    }
}
