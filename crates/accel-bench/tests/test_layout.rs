//! The workspace's integration tests are one binary per crate (`autotests = false`, one
//! `[[test]]` root that declares each file of `tests/` as a module; docs/ci.md says why). Cargo then
//! no longer finds a new test file by itself: this test fails when a file or folder of a crate's
//! `tests/` is declared by none of that crate's `[[test]]` roots, so no test can silently stop
//! running.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// The module names a test root declares (`mod name;` lines, outside comments).
fn declared_modules(root: &str) -> BTreeSet<String> {
    root.lines()
        .filter_map(|l| {
            let l = l.trim();
            let rest = l
                .strip_prefix("mod ")
                .or_else(|| l.strip_prefix("pub mod "))?;
            let name = rest.strip_suffix(';')?.trim();
            name.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
                .then(|| name.to_string())
        })
        .collect()
}

/// The module names of the files and folders in a `tests/` folder (`x.rs` and `x/mod.rs` are `x`;
/// other files, such as data folders without `mod.rs`, are not modules).
fn test_files(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for e in fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_str().unwrap().to_string();
        if p.extension().is_some_and(|x| x == "rs") || p.join("mod.rs").is_file() {
            out.insert(name);
        }
    }
    out
}

/// Problems of one crate's layout (empty when every file is declared by a root).
fn layout_problems(krate: &Path) -> Vec<String> {
    let manifest: toml::Table = fs::read_to_string(krate.join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let tests_dir = krate.join("tests");
    let autotests = manifest["package"]
        .get("autotests")
        .and_then(|v| v.as_bool())
        .unwrap_or(true);
    if autotests || !tests_dir.is_dir() {
        return Vec::new();
    }
    let roots: Vec<PathBuf> = manifest
        .get("test")
        .and_then(|t| t.as_array())
        .map(|a| {
            a.iter()
                .map(|t| krate.join(t["path"].as_str().expect("[[test]] with a path")))
                .collect()
        })
        .unwrap_or_default();
    let mut problems = Vec::new();
    let mut declared = BTreeSet::new();
    let mut root_names = BTreeSet::new();
    for r in &roots {
        match fs::read_to_string(r) {
            Ok(text) => declared.extend(declared_modules(&text)),
            Err(e) => problems.push(format!("[[test]] root {}: {e}", r.display())),
        }
        root_names.insert(r.file_stem().unwrap().to_str().unwrap().to_string());
    }
    for f in test_files(&tests_dir) {
        if !declared.contains(&f) && !root_names.contains(&f) {
            problems.push(format!(
                "{}: tests/{f} is declared by no [[test]] root ({}); add `mod {f};` to one",
                krate.display(),
                roots
                    .iter()
                    .map(|r| r.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    problems
}

#[test]
fn every_test_file_is_declared_by_a_test_root() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut checked = 0;
    let mut problems = Vec::new();
    for e in fs::read_dir(crates).unwrap() {
        let krate = e.unwrap().path();
        if krate.join("Cargo.toml").is_file() {
            checked += 1;
            problems.extend(layout_problems(&krate));
        }
    }
    assert!(
        checked >= 4,
        "found only {checked} crates in {}",
        crates.display()
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn an_undeclared_test_file_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let k = dir.path();
    fs::create_dir_all(k.join("tests/support")).unwrap();
    fs::write(
        k.join("Cargo.toml"),
        "[package]\nname = \"x\"\nautotests = false\n\n[[test]]\nname = \"integration\"\n\
         path = \"tests/integration.rs\"\n",
    )
    .unwrap();
    fs::write(
        k.join("tests/integration.rs"),
        "//! root\nmod a;\nmod support;\n",
    )
    .unwrap();
    fs::write(k.join("tests/a.rs"), "").unwrap();
    fs::write(k.join("tests/support/mod.rs"), "").unwrap();
    assert_eq!(layout_problems(k), Vec::<String>::new());
    fs::write(k.join("tests/b.rs"), "").unwrap();
    let p = layout_problems(k);
    assert_eq!(p.len(), 1, "{p:?}");
    assert!(
        p[0].contains("tests/b is declared by no [[test]] root"),
        "{p:?}"
    );
}
