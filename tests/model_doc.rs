//! Every `model.md §n` cited anywhere in the repository (code, docs, help text, the page)
//! names a section that `docs/model.md` has, and nothing cites the old external specification.

mod common;

use common::root;
use std::path::{Path, PathBuf};

/// The section numbers `n` of the headings `## n. Title` of the model document.
fn sections(model: &str) -> Vec<u32> {
    model
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|l| l.split_once('.'))
        .filter_map(|(n, _)| n.parse().ok())
        .collect()
}

/// Every section number cited as `model.md §a`, `model.md §a/§b`, `model.md §a and §b`.
fn citations(text: &str) -> Vec<u32> {
    const KEY: &str = "model.md §";
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find(KEY) {
        rest = &rest[at + KEY.len()..];
        loop {
            let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
            match digits.parse() {
                Ok(n) => out.push(n),
                Err(_) => {
                    out.push(0); // `§` without a number: never a section
                    break;
                }
            }
            rest = &rest[digits.len()..];
            let Some(next) = ["/§", " and §", ", §", "-§"]
                .iter()
                .find_map(|sep| rest.strip_prefix(sep))
            else {
                break;
            };
            rest = next;
        }
    }
    out
}

fn walk(dir: &Path, files: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let name = name.to_string_lossy();
        // what .gitignore leaves out (build output, the fuzzer's corpus)
        let ignored = ["target", "node_modules", "pkg", "corpus", "artifacts"];
        if name.starts_with('.') || ignored.contains(&name.as_ref()) {
            continue;
        }
        if path.is_dir() {
            walk(&path, files);
        } else if std::fs::read_to_string(&path).is_ok() {
            files.push(path); // text files only
        }
    }
}

/// The name of the specification that lived outside the repository (spelled in two
/// halves so that this file does not cite it itself).
fn old_name() -> String {
    ["SP", "EC"].concat()
}

#[test]
fn the_parser_reads_every_form_of_citation() {
    assert_eq!(citations("see model.md §2."), vec![2]);
    assert_eq!(
        citations("(model.md §2/§4, x) model.md §1 and §6"),
        vec![2, 4, 1, 6]
    );
    assert_eq!(citations("model.md §x"), vec![0]);
    assert!(citations(&format!("{} §2 and §3", old_name())).is_empty());
}

#[test]
fn every_cited_section_exists() {
    let model = std::fs::read_to_string(root().join("docs/model.md")).unwrap();
    let have = sections(&model);
    assert!(
        (1..=9).all(|n| have.contains(&n)),
        "the model document's sections: {have:?}"
    );
    let mut files = Vec::new();
    walk(&root(), &mut files);
    let mut cited = 0;
    let mut bad = Vec::new();
    for path in &files {
        if path.ends_with("tests/model_doc.rs") {
            continue; // its own examples
        }
        let text = std::fs::read_to_string(path).unwrap();
        for n in citations(&text) {
            cited += 1;
            if !have.contains(&n) {
                bad.push(format!("{}: model.md §{n}", path.display()));
            }
        }
        let old = old_name();
        if text.contains(&format!("{old} §")) || text.contains(&format!("{old}.md")) {
            bad.push(format!(
                "{}: cites {old}, which is not in the repository",
                path.display()
            ));
        }
    }
    assert!(
        cited > 30,
        "only {cited} citations found: is the walk reading the tree?"
    );
    assert!(bad.is_empty(), "unresolved citations:\n{}", bad.join("\n"));
}

/// The names following `key` in `text` (`cargo bench --bench NAME`, `--example NAME`):
/// the word after it, up to a space, a backtick or the end of the line.
fn named_after<'a>(text: &'a str, key: &str) -> Vec<&'a str> {
    text.match_indices(key)
        .map(|(at, _)| {
            let rest = &text[at + key.len()..];
            let end = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .filter(|name| !name.is_empty() && *name != "NAME")
        .collect()
}

/// The `[[bench]]` and `[[example]]` names of a manifest, and the example files of its
/// crate (`examples/*.rs` are examples without an entry).
fn targets(manifest: &Path, kind: &str) -> Vec<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut names: Vec<String> = text
        .split(&format!("[[{kind}]]"))
        .skip(1)
        .filter_map(|block| {
            block
                .lines()
                .find_map(|l| l.trim().strip_prefix("name = "))
                .map(|n| n.trim_matches('"').to_string())
        })
        .collect();
    if kind == "example"
        && let Ok(dir) = std::fs::read_dir(manifest.parent().unwrap().join("examples"))
    {
        names.extend(dir.flatten().filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_suffix(".rs").map(str::to_owned)
        }));
    }
    names
}

/// Every benchmark, example and script a document or a script names exists: `cargo bench
/// --bench NAME` a bench target, `--example NAME` an example, `bash benches/X.sh` and
/// `node web/bench/X.mjs` a file (so that the documented reproduction runs to its end).
#[test]
fn every_documented_benchmark_command_exists() {
    let benches = targets(&root().join("Cargo.toml"), "bench");
    let examples = [
        targets(&root().join("Cargo.toml"), "example"),
        targets(&root().join("crates/tdfilter/Cargo.toml"), "example"),
    ]
    .concat();
    assert!(benches.contains(&"step".to_string()), "{benches:?}");
    let mut documents = vec![root().join("README.md"), root().join("benches/run-all.sh")];
    for dir in ["docs", "benches"] {
        for entry in std::fs::read_dir(root().join(dir)).unwrap().flatten() {
            let path = entry.path();
            if path.extension().is_some_and(|e| e == "md" || e == "sh") {
                documents.push(path);
            }
        }
    }
    let mut bad = Vec::new();
    let mut seen = 0;
    for path in &documents {
        let text = std::fs::read_to_string(path).unwrap();
        for name in named_after(&text, "--bench ") {
            seen += 1;
            if !benches.iter().any(|b| b == name) {
                bad.push(format!("{}: --bench {name}", path.display()));
            }
        }
        for name in named_after(&text, "--example ") {
            seen += 1;
            if !examples.iter().any(|b| b == name) {
                bad.push(format!("{}: --example {name}", path.display()));
            }
        }
        for key in ["bash benches/", "node web/bench/", "bash web/", "bash .ci/"] {
            for (at, _) in text.match_indices(key) {
                let rest = &text[at + key.split(' ').next().unwrap_or("").len() + 1..];
                let file = rest
                    .split(|c: char| c.is_whitespace() || "`)|\"';".contains(c))
                    .next()
                    .unwrap_or("");
                seen += 1;
                if !root().join(file).is_file() {
                    bad.push(format!("{}: {file} does not exist", path.display()));
                }
            }
        }
    }
    assert!(
        seen > 10,
        "only {seen} commands found: is the scan reading the documents?"
    );
    assert!(
        bad.is_empty(),
        "documented commands that do not exist:\n{}",
        bad.join("\n")
    );
}
