//! The documentation names only what the repository holds: every path that README.md and
//! docs/*.md name (in `code`, or as a link) exists.

use std::path::{Path, PathBuf};

const TOP: [&str; 9] = [
    "configs/",
    "docs/",
    "crates/",
    "python/",
    "tests/",
    "benches/",
    "examples/",
    "fuzz/",
    ".ci/",
];

/// `a{b,c}d` → `abd`, `acd` (one brace group, as the docs write them).
fn expand(p: &str) -> Vec<String> {
    match (p.find('{'), p.find('}')) {
        (Some(a), Some(b)) if a < b => p[a + 1..b]
            .split(',')
            .flat_map(|alt| expand(&format!("{}{alt}{}", &p[..a], &p[b + 1..])))
            .collect(),
        _ => vec![p.to_string()],
    }
}

/// The repository paths a Markdown text names: words inside backticks that start with a
/// top-level directory, and relative link targets (resolved against `dir`).
fn named_paths(text: &str, dir: &Path, root: &Path) -> Vec<(String, PathBuf)> {
    let mut out = vec![];
    for (i, chunk) in text.split('`').enumerate() {
        if i % 2 == 0 {
            continue;
        }
        for word in chunk.split_whitespace() {
            let w = word.trim_end_matches([',', '.', ';', ':', ')']);
            if !TOP.iter().any(|t| w.starts_with(t)) {
                continue;
            }
            // patterns and placeholders are not paths
            if w.contains(['<', '*', '$', '=']) || w.contains("NNNN") || w.contains("...") {
                continue;
            }
            let w = w.split(':').next().unwrap_or(w);
            for p in expand(w) {
                out.push((p.clone(), root.join(&p)));
            }
        }
    }
    let mut rest = text;
    while let Some(k) = rest.find("](") {
        rest = &rest[k + 2..];
        let target = rest.split(')').next().unwrap_or("");
        let target = target.split('#').next().unwrap_or("");
        if !target.is_empty() && !target.contains("://") {
            out.push((target.to_string(), dir.join(target)));
        }
    }
    out
}

#[test]
fn every_path_the_readme_and_docs_name_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut pages = vec![root.join("README.md")];
    for e in std::fs::read_dir(root.join("docs")).expect("docs/") {
        let p = e.expect("entry").path();
        if p.extension().is_some_and(|x| x == "md") {
            pages.push(p);
        }
    }
    let mut missing = vec![];
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).expect("page");
        let dir = page.parent().expect("dir");
        for (name, path) in named_paths(&text, dir, root) {
            checked += 1;
            if !path.exists() {
                missing.push(format!("{}: {name}", page.display()));
            }
        }
    }
    assert!(
        checked > 50,
        "only {checked} paths found: the scan is broken"
    );
    assert!(
        missing.is_empty(),
        "named but absent:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_scan_finds_code_paths_links_and_brace_groups() {
    let root = Path::new("/r");
    let found = named_paths(
        "see `configs/sweeps/fig1c_{linear,exponential}.toml`, `out/s1/run.h5` and [m](model.md#x)",
        Path::new("/r/docs"),
        root,
    );
    let names: Vec<&str> = found.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "configs/sweeps/fig1c_linear.toml",
            "configs/sweeps/fig1c_exponential.toml",
            "model.md"
        ]
    );
    assert_eq!(found[2].1, Path::new("/r/docs/model.md"));
}
