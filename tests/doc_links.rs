//! Every relative link of the documentation resolves: `README.md`, every
//! Markdown file under `docs/`, `fuzz/README.md` and every
//! `crates/*/README.md` (a crate README added later is picked up by itself).
//!
//! A link is an inline link or image `[text](target)` / `![alt](target)` or
//! a reference definition `[label]: target`; a reference `[text][label]`
//! must have its definition in the same file. Links inside fenced code
//! blocks and code spans are not links. `http(s):`, `mailto:` and other
//! scheme links are skipped. A relative target must exist (relative to the
//! file; `/path` relative to the repository), and a `#anchor` into a
//! Markdown file (or `#anchor` alone, into the same file) must name one of
//! its headings as GitHub spells the anchor: lower case, everything but
//! letters, digits, `_`, `-` and spaces removed, spaces turned into `-`,
//! and a repeated heading suffixed `-1`, `-2`, ….
//!
//! A failure lists every broken link as `FILE:LINE: `TARGET`: why`.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// One broken link: where it is, what it says, why it is broken.
#[derive(Debug, PartialEq)]
struct Broken {
    file: PathBuf,
    line: usize,
    target: String,
    why: String,
}

impl std::fmt::Display for Broken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}: `{}`: {}",
            self.file.display(),
            self.line,
            self.target,
            self.why
        )
    }
}

/// The lines of `text` that are not inside a fenced code block, with their
/// 1-based numbers.
fn outside_fences(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut fence: Option<(char, usize)> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        let marker = trimmed.chars().next().filter(|c| *c == '`' || *c == '~');
        if let Some(c) = marker {
            let run = trimmed.chars().take_while(|x| *x == c).count();
            if run >= 3 {
                match fence {
                    None => {
                        fence = Some((c, run));
                        continue;
                    }
                    Some((fc, fr)) if fc == c && run >= fr && trimmed[run..].trim().is_empty() => {
                        fence = None;
                        continue;
                    }
                    Some(_) => {}
                }
            }
        }
        if fence.is_none() {
            out.push((i + 1, line));
        }
    }
    out
}

/// [`outside_fences`] with every code span blanked out (same length, so
/// nothing of them is taken for a link).
fn prose_lines(text: &str) -> Vec<(usize, String)> {
    outside_fences(text)
        .into_iter()
        .map(|(n, line)| (n, blank_code_spans(line)))
        .collect()
}

/// `line` with every code span (`` `…` ``, `` ``…`` ``) replaced by spaces.
fn blank_code_spans(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = chars.clone();
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '`' {
            i += 1;
            continue;
        }
        let run = chars[i..].iter().take_while(|c| **c == '`').count();
        // The closing run of the same length.
        let mut j = i + run;
        let mut close = None;
        while j < chars.len() {
            if chars[j] == '`' {
                let r = chars[j..].iter().take_while(|c| **c == '`').count();
                if r == run {
                    close = Some(j);
                    break;
                }
                j += r;
            } else {
                j += 1;
            }
        }
        match close {
            Some(j) => {
                for c in &mut out[i..j + run] {
                    *c = ' ';
                }
                i = j + run;
            }
            None => i += run,
        }
    }
    out.into_iter().collect()
}

/// The text of a heading line (`#` … `######`), or `None`.
fn heading_text(line: &str) -> Option<String> {
    let t = line.trim_start();
    if line.len() - t.len() > 3 {
        return None; // an indented code block
    }
    let level = t.chars().take_while(|c| *c == '#').count();
    if level == 0 || level > 6 {
        return None;
    }
    let rest = &t[level..];
    if !(rest.is_empty() || rest.starts_with(' ') || rest.starts_with('\t')) {
        return None;
    }
    // An optional closing sequence of `#`s.
    let rest = rest.trim();
    let rest = match rest.trim_end_matches('#') {
        r if r.len() < rest.len() && (r.is_empty() || r.ends_with(' ')) => r.trim_end(),
        _ => rest,
    };
    Some(rest.to_string())
}

/// The rendered text of a heading's Markdown: code-span backticks,
/// emphasis stars, HTML tags and link syntax removed (link text kept).
fn rendered(markdown: &str) -> String {
    let mut out = String::new();
    let chars: Vec<char> = markdown.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        match chars[i] {
            '`' | '*' => i += 1,
            '<' => match chars[i..].iter().position(|c| *c == '>') {
                Some(p) => i += p + 1,
                None => {
                    out.push('<');
                    i += 1;
                }
            },
            // `](target)` of a link: drop the target.
            ']' if chars.get(i + 1) == Some(&'(') => {
                match chars[i + 1..].iter().position(|c| *c == ')') {
                    Some(p) => i += p + 2,
                    None => i += 1,
                }
            }
            '[' | ']' => i += 1,
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    out
}

/// GitHub's anchor of a heading's rendered text (before the `-N` suffix
/// of repeated headings).
fn slug(text: &str) -> String {
    text.trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// Every anchor of a Markdown text: its headings' slugs (repeats suffixed)
/// and explicit `<a name="…">` / `id="…"` anchors.
fn anchors(text: &str) -> HashSet<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = HashSet::new();
    for (_, line) in outside_fences(text) {
        if let Some(h) = heading_text(line) {
            let base = slug(&rendered(&h));
            let n = seen.entry(base.clone()).or_insert(0);
            out.insert(if *n == 0 {
                base.clone()
            } else {
                format!("{base}-{n}")
            });
            *n += 1;
            continue;
        }
        let line = blank_code_spans(line);
        for key in ["name=\"", "id=\""] {
            let mut rest = line.as_str();
            while let Some(p) = rest.find(key) {
                rest = &rest[p + key.len()..];
                if let Some(end) = rest.find('"') {
                    out.insert(rest[..end].to_string());
                }
            }
        }
    }
    out
}

/// A link found in a file: its line and its raw target.
#[derive(Debug, PartialEq)]
struct Link {
    line: usize,
    target: String,
}

/// The target of an inline link starting right after its `(`: up to the
/// matching `)`, without `<…>` and without a title.
fn inline_target(after: &str) -> Option<String> {
    let after = after.trim_start();
    if let Some(rest) = after.strip_prefix('<') {
        return rest.find('>').map(|e| rest[..e].to_string());
    }
    let mut depth = 0usize;
    let mut end = None;
    for (i, c) in after.char_indices() {
        match c {
            '(' => depth += 1,
            ')' if depth == 0 => {
                end = Some(i);
                break;
            }
            ')' => depth -= 1,
            _ => {}
        }
    }
    let inner = &after[..end?];
    // `target "title"`: the target ends at the first space.
    Some(inner.split_whitespace().next().unwrap_or("").to_string())
}

/// Every link of a Markdown text (inline links, images, reference
/// definitions), and every `[text][label]` reference whose label has no
/// definition (its target is `[label]`).
fn links(text: &str) -> (Vec<Link>, Vec<Link>) {
    let lines = prose_lines(text);
    let mut found = Vec::new();
    let mut definitions = HashSet::new();
    for (n, line) in &lines {
        // A reference definition: `[label]: target` at the start of a line.
        let t = line.trim_start();
        if t.starts_with('[') && !t.starts_with("[^") {
            if let Some(close) = t.find("]:") {
                let label = &t[1..close];
                if !label.is_empty() && !label.contains(']') {
                    definitions.insert(label.to_lowercase());
                    let target = t[close + 2..].split_whitespace().next().unwrap_or("");
                    let target = target.trim_start_matches('<').trim_end_matches('>');
                    found.push(Link {
                        line: *n,
                        target: target.to_string(),
                    });
                    continue;
                }
            }
        }
        let mut rest = line.as_str();
        while let Some(p) = rest.find("](") {
            if let Some(target) = inline_target(&rest[p + 2..]) {
                found.push(Link { line: *n, target });
            }
            rest = &rest[p + 2..];
        }
    }
    // Full references `[text][label]` and collapsed ones `[label][]`.
    let mut undefined = Vec::new();
    for (n, line) in &lines {
        let mut rest = line.as_str();
        while let Some(p) = rest.find("][") {
            let after = &rest[p + 2..];
            if let Some(e) = after.find(']') {
                let mut label = after[..e].to_string();
                if label.is_empty() {
                    // Collapsed: the label is the text before.
                    let before = &rest[..p];
                    label = before[before.rfind('[').map_or(0, |s| s + 1)..].to_string();
                }
                if !label.is_empty() && !definitions.contains(&label.to_lowercase()) {
                    undefined.push(Link {
                        line: *n,
                        target: format!("[{label}]"),
                    });
                }
            }
            rest = &rest[p + 2..];
        }
    }
    (found, undefined)
}

/// Whether a target leaves the repository's files: a URL of any scheme
/// (`https:`, `mailto:`, …).
fn is_external(target: &str) -> bool {
    match target.find(':') {
        Some(p) => {
            let scheme = &target[..p];
            !scheme.is_empty()
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
                && !target[..p].contains('/')
        }
        None => false,
    }
}

/// `%XX` escapes of a link target decoded (`%20` → space).
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok());
        if bytes[i] == b'%' {
            if let Some(b) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The broken links of the Markdown file `file` (its text `text`) in the
/// repository at `root`.
fn check_file(root: &Path, file: &Path, text: &str) -> Vec<Broken> {
    let (found, undefined) = links(text);
    let rel = file.strip_prefix(root).unwrap_or(file).to_path_buf();
    let broken = |line, target: &str, why: String| Broken {
        file: rel.clone(),
        line,
        target: target.to_string(),
        why,
    };
    let mut out: Vec<Broken> = undefined
        .into_iter()
        .map(|l| {
            broken(
                l.line,
                &l.target,
                "reference without a definition in this file".into(),
            )
        })
        .collect();
    let dir = file.parent().unwrap_or(root);
    for Link { line, target } in found {
        if target.is_empty() {
            out.push(broken(line, &target, "empty link target".into()));
            continue;
        }
        if is_external(&target) {
            continue;
        }
        let (path_part, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        let path_part = percent_decode(path_part.split('?').next().unwrap_or(""));
        let resolved = if path_part.is_empty() {
            file.to_path_buf()
        } else if let Some(abs) = path_part.strip_prefix('/') {
            root.join(abs)
        } else {
            dir.join(&path_part)
        };
        if !resolved.exists() {
            out.push(broken(
                line,
                &target,
                format!("{} does not exist", display_from(root, &resolved)),
            ));
            continue;
        }
        let Some(anchor) = anchor.filter(|a| !a.is_empty()) else {
            continue;
        };
        let is_markdown = resolved
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("md"));
        if !is_markdown || resolved.is_dir() {
            continue; // line anchors of code files (`#L10`) are GitHub's business
        }
        let Ok(target_text) = std::fs::read_to_string(&resolved) else {
            out.push(broken(line, &target, "cannot be read".into()));
            continue;
        };
        let anchor = percent_decode(anchor);
        if !anchors(&target_text).contains(&anchor) {
            out.push(broken(
                line,
                &target,
                format!(
                    "{} has no heading with the anchor #{anchor}",
                    display_from(root, &resolved)
                ),
            ));
        }
    }
    out.sort_by_key(|b| b.line);
    out
}

/// `path` relative to `root`, with `..` resolved where it can be.
fn display_from(root: &Path, path: &Path) -> String {
    let mut parts: Vec<std::path::Component> = Vec::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir if !parts.is_empty() => {
                parts.pop();
            }
            std::path::Component::CurDir => {}
            c => parts.push(c),
        }
    }
    let clean: PathBuf = parts.iter().collect();
    clean
        .strip_prefix(root)
        .unwrap_or(&clean)
        .display()
        .to_string()
}

/// The documentation files of the repository at `root`.
fn doc_files(root: &Path) -> Vec<PathBuf> {
    let mut files = vec![root.join("README.md")];
    let mut stack = vec![root.join("docs")];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "md") {
                files.push(p);
            }
        }
    }
    files.push(root.join("fuzz/README.md"));
    if let Ok(crates) = std::fs::read_dir(root.join("crates")) {
        for e in crates.flatten() {
            let readme = e.path().join("README.md");
            if readme.is_file() {
                files.push(readme);
            }
        }
    }
    files.retain(|f| f.is_file());
    files.sort();
    files
}

#[test]
fn every_relative_link_of_the_docs_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = doc_files(root);
    for needed in ["README.md", "docs/README.md"] {
        assert!(
            files.contains(&root.join(needed)),
            "{needed} is missing: the link check has nothing to start from"
        );
    }
    let mut broken = Vec::new();
    let mut links_seen = 0;
    for file in &files {
        let text = std::fs::read_to_string(file)
            .unwrap_or_else(|e| panic!("{}: cannot read: {e}", file.display()));
        links_seen += links(&text).0.len();
        broken.extend(check_file(root, file, &text));
    }
    assert!(links_seen > 0, "no links found in {} files", files.len());
    assert!(
        broken.is_empty(),
        "{} broken link(s) in the docs ({} files, {links_seen} links checked):\n{}",
        broken.len(),
        files.len(),
        broken
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn anchors_follow_github_rules() {
    let text = "# capsimo\n\
                ## Table 1: what capsimo finds\n\
                ## Sweeps: many variants (`capsimo sweep`)\n\
                ## Notes\n\
                ## Notes\n\
                ### The `[criterion]` table, **weights** and [links](x.md) #\n\
                ```\n\
                ## Not a heading (in a code block)\n\
                ```\n\
                #Not a heading either\n\
                ## Fuel – and NOx × 2, `fuel_g`\n";
    let a = anchors(text);
    for expected in [
        "capsimo",
        "table-1-what-capsimo-finds",
        "sweeps-many-variants-capsimo-sweep",
        "notes",
        "notes-1",
        "the-criterion-table-weights-and-links",
        "fuel--and-nox--2-fuel_g",
    ] {
        assert!(a.contains(expected), "missing #{expected} in {a:?}");
    }
    assert_eq!(a.len(), 7, "{a:?}");
}

#[test]
fn a_broken_link_is_reported_with_file_line_and_target() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir_all(root.join("docs")).unwrap();
    std::fs::write(root.join("docs/maps.md"), "# Maps\n## The map file\n").unwrap();
    std::fs::write(root.join("src.rs"), "").unwrap();
    let readme = "# Title\n\
                  See [maps](docs/maps.md), [the file](docs/maps.md#the-map-file),\n\
                  [top](#title), [code](/src.rs#L3), <https://example.org>,\n\
                  [web](https://example.org/x.md) and [mail](mailto:a@b.c).\n\
                  `[not a link](nowhere.md)` and\n\
                  ```\n[nor this](nowhere.md)\n```\n\
                  [gone](docs/gone.md) and [bad anchor](docs/maps.md#the-maps-file)\n\
                  ![figure](docs/fig.png) [here](#nowhere) [ref][maps] [undefined][nolabel]\n\
                  \n\
                  [maps]: docs/maps.md\n\
                  [old]: docs/old.md \"a title\"\n";
    let path = root.join("README.md");
    std::fs::write(&path, readme).unwrap();
    let broken = check_file(root, &path, readme);
    let got: Vec<(usize, &str)> = broken.iter().map(|b| (b.line, b.target.as_str())).collect();
    assert_eq!(
        got,
        [
            (9, "docs/gone.md"),
            (9, "docs/maps.md#the-maps-file"),
            (10, "[nolabel]"),
            (10, "docs/fig.png"),
            (10, "#nowhere"),
            (13, "docs/old.md"),
        ],
        "{broken:#?}"
    );
    let message = broken[0].to_string();
    assert_eq!(
        message,
        "README.md:9: `docs/gone.md`: docs/gone.md does not exist"
    );
    assert!(
        broken[1]
            .why
            .contains("no heading with the anchor #the-maps-file")
    );
}
