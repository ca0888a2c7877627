//! `extend`: the Theorem 2 construction printed as text and as JSON, against golden files.

use crate::common::{example, golden, run_ok};

#[test]
fn extend_golden_text_and_json() {
    let path = example("paper-fig1.toml");
    let o = run_ok(&["extend", path.to_str().unwrap()]);
    let text = String::from_utf8(o.stdout).unwrap();
    // the construction is inspectable: model.md §3's a2 term, 1-based, and what it adds
    assert!(text.contains("a2[2][3][2] = 1"), "{text}");
    assert!(text.contains("x2 += theta · x2(t-h)"), "{text}");
    golden("paper-fig1.extend.txt", &text);
    let o = run_ok(&["extend", path.to_str().unwrap(), "--json"]);
    let json = String::from_utf8(o.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["parameters"][0], "theta");
    assert_eq!(v["a2"][0]["j"], 2);
    golden("paper-fig1.extend.json", &json);
}
