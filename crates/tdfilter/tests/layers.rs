//! The library's layers are true: every `crate::` path in a source file names a module of
//! its own layer or of one below it (lib.rs's "Layout"). A path through a re-export of
//! lib.rs (`crate::Error`, `crate::Grid`, …) is refused outside lib.rs: it would hide
//! which layer it uses. Comments are not read (a doc link may point anywhere).

use std::path::{Path, PathBuf};

/// The layers from the ground up; a file of one may use its own and those before it.
const LAYERS: &[(&str, &[&str])] = &[
    ("ground", &["error", "types", "columns"]),
    ("helpers", &["names", "small", "validate", "ring"]),
    ("model", &["model"]),
    ("estimators", &["estimators"]),
    ("run", &["run"]),
    ("case", &["case"]),
    ("studies", &["studies"]),
    ("io", &["io"]),
];

/// The layer of a top-level module, if it is one.
fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, m)| m.contains(&module))
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a `crate::` path names, for every such path in `code` (comments
/// removed), with its line.
fn crate_paths(code: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (i, line) in code.lines().enumerate() {
        let line = match line.find("//") {
            Some(c) => &line[..c],
            None => line,
        };
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            let before = rest[..at].chars().next_back();
            rest = &rest[at + "crate::".len()..];
            // `$crate::` in a macro is the same crate; an identifier ending in `crate` is not
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            if let Some(group) = rest.strip_prefix('{') {
                // `use crate::{a::…, b, …}`: each top-level name of the group
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let name: String = item
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        found.push((i + 1, name));
                    }
                }
                continue;
            }
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                found.push((i + 1, name));
            }
        }
    }
    found
}

#[test]
fn no_source_file_uses_a_layer_above_its_own() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    assert!(
        files.len() > 20,
        "the sources were not found under {}",
        src.display()
    );
    let mut wrong = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_owned();
        if top == "lib" {
            continue;
        }
        let own = layer(&top).unwrap_or_else(|| {
            panic!(
                "{}: a module in no layer; add it to LAYERS and to lib.rs's Layout",
                rel.display()
            )
        });
        let code = std::fs::read_to_string(file).unwrap();
        for (line, module) in crate_paths(&code) {
            match layer(&module) {
                Some(used) if used <= own => {}
                Some(used) => wrong.push(format!(
                    "{}:{line}: the {} layer uses crate::{module} of the {} layer above it",
                    rel.display(),
                    LAYERS[own].0,
                    LAYERS[used].0
                )),
                None => wrong.push(format!(
                    "{}:{line}: crate::{module} is a re-export of lib.rs; name its module",
                    rel.display()
                )),
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "imports that run back up:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn the_check_sees_an_upward_import_a_group_and_a_re_export() {
    let code = "use crate::model::Grid;\nuse crate::{io::csv, error::Error};\n// crate::studies\nfn f() -> crate::Result<()> { $crate::error::x() }";
    let found: Vec<String> = crate_paths(code).into_iter().map(|(_, m)| m).collect();
    assert_eq!(found, ["model", "io", "error", "Result", "error"]);
    assert!(layer("io") > layer("model"));
    assert_eq!(layer("Result"), None);
}
