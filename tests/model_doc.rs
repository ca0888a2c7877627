//! Every `model.md §n` cited anywhere in the repository (code, docs, help text, the page)
//! names a section that `docs/model.md` has, and nothing cites the old external specification.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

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
