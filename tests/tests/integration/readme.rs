//! README.md and the pages of docs/ link to each other: every relative link must name a file or
//! folder that exists, every `#anchor` into a Markdown page a heading of that page (GitHub's
//! heading anchors), and every `docs/...` path README names in backticks must exist. No build of
//! the workspace's binaries is needed: this only reads the Markdown.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The workspace root (this crate is `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// README.md and every docs/*.md, as paths relative to `root`.
fn pages(root: &Path) -> Vec<PathBuf> {
    let mut pages = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ is readable")
        .map(|e| e.expect("a docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md") && p.is_file())
        .map(|p| p.strip_prefix(root).expect("under the root").to_path_buf())
        .collect();
    docs.sort();
    pages.extend(docs);
    pages
}

/// The page's lines outside fenced code blocks (``` or ~~~), with their line numbers (from 1).
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut fence: Option<&str> = None;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let marker = if t.starts_with("```") {
            Some("```")
        } else if t.starts_with("~~~") {
            Some("~~~")
        } else {
            None
        };
        match (fence, marker) {
            (None, Some(m)) => fence = Some(m),
            (Some(f), Some(m)) if f == m => fence = None,
            (None, None) => out.push((i + 1, line)),
            _ => {}
        }
    }
    out
}

/// Splits a line into its text outside code spans (code spans replaced by a space) and the
/// contents of its code spans (a run of N backticks up to the next run of exactly N).
fn split_code_spans(line: &str) -> (String, Vec<String>) {
    let chars: Vec<char> = line.chars().collect();
    let (mut text, mut spans) = (String::new(), Vec::new());
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '`' {
            text.push(chars[i]);
            i += 1;
            continue;
        }
        let n = chars[i..].iter().take_while(|&&c| c == '`').count();
        let start = i + n;
        let mut j = start;
        let mut close = None;
        while j < chars.len() {
            if chars[j] == '`' {
                let m = chars[j..].iter().take_while(|&&c| c == '`').count();
                if m == n {
                    close = Some(j);
                    break;
                }
                j += m;
            } else {
                j += 1;
            }
        }
        match close {
            Some(j) => {
                spans.push(
                    chars[start..j]
                        .iter()
                        .collect::<String>()
                        .trim()
                        .to_string(),
                );
                text.push(' ');
                i = j + n;
            }
            None => {
                // An unmatched run is literal text.
                text.extend(&chars[i..start]);
                i = start;
            }
        }
    }
    (text, spans)
}

/// The targets of the inline links and images `[text](target)` of a text without code spans,
/// and of reference definitions `[label]: target`.
fn link_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let t = text.trim_start();
    if t.starts_with('[') {
        if let Some(close) = t.find("]:") {
            if let Some(target) = t[close + 2..].split_whitespace().next() {
                out.push(target.trim_matches(|c| c == '<' || c == '>').to_string());
            }
        }
    }
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let end = after.find(')').unwrap_or(after.len());
        let target = after[..end].split_whitespace().next().unwrap_or("");
        out.push(target.trim_matches(|c| c == '<' || c == '>').to_string());
        rest = &after[end..];
    }
    out
}

/// GitHub's anchor of a heading's text: the rendered text (a code span's contents, a link's
/// text), lowercased, spaces to `-`, every character but letters, digits, `-` and `_` dropped.
fn anchor(heading: &str) -> String {
    // Backticks are punctuation, dropped below, so a code span renders as its contents.
    let rendered = heading;
    // A link renders as its text: drop `](target)` and the `[`.
    let mut plain = String::new();
    let mut rest = rendered;
    while let Some(at) = rest.find("](") {
        plain.push_str(&rest[..at]);
        let after = &rest[at + 2..];
        rest = after.find(')').map_or("", |e| &after[e + 1..]);
    }
    plain.push_str(rest);
    plain
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// Every anchor a Markdown page offers: its headings' (a repeated heading gets `-1`, `-2`, ...,
/// as on GitHub) and explicit `<a name="...">` or `id="..."`.
fn anchors(text: &str) -> Vec<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::new();
    for (_, line) in prose_lines(text) {
        let t = line.trim_start();
        let hashes = t.chars().take_while(|&c| c == '#').count();
        if (1..=6).contains(&hashes) && t[hashes..].starts_with(' ') {
            let heading = t[hashes..].trim().trim_end_matches('#').trim();
            let base = anchor(heading);
            let n = seen.entry(base.clone()).or_insert(0);
            out.push(if *n == 0 {
                base.clone()
            } else {
                format!("{base}-{n}")
            });
            *n += 1;
        }
        for key in ["name=\"", "id=\""] {
            let mut rest = line;
            while let Some(at) = rest.find(key) {
                let after = &rest[at + key.len()..];
                let end = after.find('"').unwrap_or(after.len());
                out.push(after[..end].to_string());
                rest = &after[end..];
            }
        }
    }
    out
}

/// The problems of one page (relative to `root`): each names the page, the line, the link and
/// what is missing.
fn check_page(root: &Path, page: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(root.join(page))
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", page.display()));
    let dir = page.parent().unwrap_or(Path::new(""));
    let own_anchors = anchors(&text);
    let mut problems = Vec::new();
    for (line_no, line) in prose_lines(&text) {
        let (outside, spans) = split_code_spans(line);
        for target in link_targets(&outside) {
            let link = format!("{}:{line_no}: link `{target}`", page.display());
            if target.is_empty() {
                problems.push(format!("{link}: the link has no target"));
                continue;
            }
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            let (path, frag) = match target.split_once('#') {
                Some((p, f)) => (p, Some(f)),
                None => (target.as_str(), None),
            };
            if path.is_empty() {
                let frag = frag.unwrap_or("");
                if !own_anchors.iter().any(|a| a == frag) {
                    problems.push(format!(
                        "{link}: {} has no heading whose anchor is `#{frag}`",
                        page.display()
                    ));
                }
                continue;
            }
            let file = root.join(dir).join(path);
            if !file.exists() {
                problems.push(format!(
                    "{link}: {} does not exist",
                    dir.join(path).display()
                ));
                continue;
            }
            if let Some(frag) = frag {
                if file.extension().is_some_and(|e| e == "md") && file.is_file() {
                    let target_text = std::fs::read_to_string(&file).unwrap_or_default();
                    if !anchors(&target_text).iter().any(|a| a == frag) {
                        problems.push(format!(
                            "{link}: {} has no heading whose anchor is `#{frag}`",
                            dir.join(path).display()
                        ));
                    }
                }
            }
        }
        if page == Path::new("README.md") {
            for span in spans {
                let Some(path) = span.split_whitespace().next() else {
                    continue;
                };
                if !path.starts_with("docs/") {
                    continue;
                }
                let path = path.split('#').next().unwrap_or(path);
                if !root.join(path).exists() {
                    problems.push(format!(
                        "{}:{line_no}: `{span}` names {path}, which does not exist",
                        page.display()
                    ));
                }
            }
        }
    }
    problems
}

#[test]
fn every_link_of_readme_and_docs_resolves() {
    let root = root();
    let pages = pages(&root);
    assert!(pages.len() > 1, "docs/ has pages: {pages:?}");
    let problems: Vec<String> = pages.iter().flat_map(|p| check_page(&root, p)).collect();
    assert!(
        problems.is_empty(),
        "{} broken link(s) or path(s) in README.md and docs/*.md:\n  {}",
        problems.len(),
        problems.join("\n  ")
    );
}

#[test]
fn readme_links_the_pages_it_moved_out() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    for page in [
        "docs/cli.md",
        "docs/scenario.md",
        "docs/hosts.md",
        "docs/controllers.md",
        "docs/model.md",
        "docs/architecture.md",
        "docs/protocol.md",
        "docs/glossary.md",
        "docs/string-stability.md",
        "docs/experiments.md",
        "BENCHMARKS.md",
    ] {
        assert!(
            readme.contains(&format!("]({page}")),
            "README.md: no link to {page}"
        );
    }
}

#[test]
fn anchors_are_githubs() {
    for (heading, want) in [
        ("Long chains: the trail law", "long-chains-the-trail-law"),
        (
            "Figures and the paper's experiments",
            "figures-and-the-papers-experiments",
        ),
        ("1. Robot (plant side)", "1-robot-plant-side"),
        (
            "Exit codes of `formation-host bridge`",
            "exit-codes-of-formation-host-bridge",
        ),
        ("`RobotMeasurement`", "robotmeasurement"),
        ("trajectory.csv", "trajectorycsv"),
        ("Robots and the formation", "robots-and-the-formation"),
        ("A [linked](x.md) heading", "a-linked-heading"),
        ("snake_case and kebab-case", "snake_case-and-kebab-case"),
    ] {
        assert_eq!(anchor(heading), want, "{heading:?}");
    }
    assert_eq!(
        anchors("# A\n\n```\n# not a heading\n```\n## A\n"),
        ["a", "a-1"]
    );
}

#[test]
fn a_broken_link_is_named_with_its_page_and_what_is_missing() {
    let dir = std::env::temp_dir().join(format!("readme-links-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    std::fs::write(dir.join("docs/there.md"), "# There\n\n## A part\n").unwrap();
    std::fs::write(
        dir.join("README.md"),
        "# Title\n\n[ok](docs/there.md#a-part) [gone](docs/gone.md) \
         [no part](docs/there.md#b-part) [here](#title) [not here](#nope) \
         `[in code](docs/ignored.md)` `docs/missing.md` `docs/there.md` \
         [web](https://example.com/x.md)\n\n```\n[fenced](docs/fenced.md)\n```\n",
    )
    .unwrap();
    let problems = check_page(&dir, Path::new("README.md"));
    std::fs::remove_dir_all(&dir).ok();
    let want = [
        "README.md:3: link `docs/gone.md`: docs/gone.md does not exist",
        "README.md:3: link `docs/there.md#b-part`: docs/there.md has no heading whose anchor is `#b-part`",
        "README.md:3: link `#nope`: README.md has no heading whose anchor is `#nope`",
        "README.md:3: `docs/missing.md` names docs/missing.md, which does not exist",
    ];
    assert_eq!(problems, want);
}
