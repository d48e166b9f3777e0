//! Every relative link in `README.md` and `docs/*.md` resolves: the file or folder it names
//! exists, and a `#anchor` names a heading of the Markdown file it points into, by GitHub's
//! heading-slug rules. External links (anything with a scheme: `https:`, `mailto:`, ...) are not
//! checked. The Markdown is parsed with pulldown-cmark (CommonMark plus GitHub's tables), so links
//! inside code spans and code blocks are not links.
//!
//! The checker works on a small file-system abstraction so that the negative tests below can run
//! it on Markdown held in memory: a broken link, a broken anchor and a broken reference must be
//! reported, naming the file, the line and the link.

use pulldown_cmark::{BrokenLink, Event, LinkType, Options, Parser, Tag, TagEnd};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// GitHub's heading slug (github-slugger): lowercase; every character that is not a letter, a
/// digit, `-`, `_` or a space is removed; each space becomes `-`. (github-slugger also keeps
/// combining marks that are not alphabetic; the docs have none.)
fn slug(heading_text: &str) -> String {
    heading_text
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a file's headings, in order, with GitHub's rule for repeated slugs: the second
/// `x` is `x-1`, the third `x-2`, and a generated name that is already taken is bumped again.
#[derive(Default)]
struct Slugger {
    occurrences: HashMap<String, usize>,
}

impl Slugger {
    fn anchor(&mut self, heading_text: &str) -> String {
        let original = slug(heading_text);
        let mut result = original.clone();
        while self.occurrences.contains_key(&result) {
            let n = self
                .occurrences
                .get_mut(&original)
                .expect("original slug was inserted");
            *n += 1;
            result = format!("{original}-{n}");
        }
        self.occurrences.insert(result.clone(), 0);
        result
    }
}

fn options() -> Options {
    Options::ENABLE_TABLES
        | Options::ENABLE_STRIKETHROUGH
        | Options::ENABLE_TASKLISTS
        | Options::ENABLE_FOOTNOTES
}

/// One link (or image) of a Markdown file: its 1-based line and its destination as written.
#[derive(Debug)]
struct Link {
    line: usize,
    dest: String,
}

/// What a Markdown file holds for the checker: its links, its heading anchors and the
/// reference-style links whose reference is not defined (`[text][missing]`).
struct Parsed {
    links: Vec<Link>,
    anchors: Vec<String>,
    broken_refs: Vec<Link>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset].matches('\n').count() + 1
}

fn parse(text: &str) -> Parsed {
    let mut broken = Vec::new();
    let mut callback = |b: BrokenLink<'_>| {
        // Only full and collapsed references (`[text][ref]`, `[ref][]`) are certainly meant as
        // links; a shortcut `[text]` is also how plain text such as `[0, 1]` reads.
        if matches!(b.link_type, LinkType::Reference | LinkType::Collapsed) {
            broken.push((b.span.start, b.reference.to_string()));
        }
        None
    };
    let parser = Parser::new_with_broken_link_callback(text, options(), Some(&mut callback));
    let mut links = Vec::new();
    let mut anchors = Vec::new();
    let mut slugger = Slugger::default();
    let mut heading: Option<String> = None;
    for (event, range) in parser.into_offset_iter() {
        match event {
            Event::Start(Tag::Heading { .. }) => heading = Some(String::new()),
            Event::End(TagEnd::Heading(_)) => {
                let text = heading.take().expect("heading started");
                anchors.push(slugger.anchor(&text));
            }
            Event::Text(t) | Event::Code(t) => {
                if let Some(h) = heading.as_mut() {
                    h.push_str(&t);
                }
            }
            Event::Start(Tag::Link { dest_url, .. })
            | Event::Start(Tag::Image { dest_url, .. }) => {
                links.push(Link {
                    line: line_of(text, range.start),
                    dest: dest_url.to_string(),
                });
            }
            _ => {}
        }
    }
    let broken_refs = broken
        .into_iter()
        .map(|(start, reference)| Link {
            line: line_of(text, start),
            dest: reference,
        })
        .collect();
    Parsed {
        links,
        anchors,
        broken_refs,
    }
}

/// A link is external when it has a URL scheme (`https:`, `mailto:`, ...) or is
/// protocol-relative (`//host/...`).
fn is_external(dest: &str) -> bool {
    if dest.starts_with("//") {
        return true;
    }
    match dest.find(':') {
        Some(i) => {
            let scheme = &dest[..i];
            let mut chars = scheme.chars();
            chars.next().is_some_and(|c| c.is_ascii_alphabetic())
                && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
        }
        None => false,
    }
}

/// `%XX` escapes decoded (a link to `my%20file.md` names `my file.md`).
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let hex = |b: u8| (b as char).to_digit(16);
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// `base_dir` joined with the relative `path`, `.` and `..` resolved, as a repository-relative
/// path with `/` separators (`""` is the root); `None` when it climbs out of the repository.
fn join(base_dir: &str, path: &str) -> Option<String> {
    let mut parts: Vec<&str> = if path.starts_with('/') {
        Vec::new()
    } else {
        base_dir.split('/').filter(|p| !p.is_empty()).collect()
    };
    for part in path.split('/') {
        match part {
            "" | "." => {}
            ".." => {
                parts.pop()?;
            }
            p => parts.push(p),
        }
    }
    Some(parts.join("/"))
}

fn parent(file: &str) -> &str {
    file.rfind('/').map_or("", |i| &file[..i])
}

/// What the checker needs of a file tree, by repository-relative path.
trait Tree {
    /// Does the file or folder exist?
    fn exists(&self, path: &str) -> bool;
    /// The text of a file (`None` for a folder or a missing file).
    fn read(&self, path: &str) -> Option<String>;
}

struct Disk(PathBuf);

impl Tree for Disk {
    fn exists(&self, path: &str) -> bool {
        self.0.join(path).exists()
    }
    fn read(&self, path: &str) -> Option<String> {
        std::fs::read_to_string(self.0.join(path)).ok()
    }
}

/// Files held in memory; a folder exists when some file lies under it.
struct Memory(BTreeMap<String, String>);

impl Tree for Memory {
    fn exists(&self, path: &str) -> bool {
        path.is_empty()
            || self.0.contains_key(path)
            || self.0.keys().any(|k| k.starts_with(&format!("{path}/")))
    }
    fn read(&self, path: &str) -> Option<String> {
        self.0.get(path).cloned()
    }
}

/// The outcome of checking some files: every problem as `file:line: link `dest`: reason`, and
/// how many relative links were checked (so that a run which found no links at all shows).
#[derive(Default)]
struct Report {
    problems: Vec<String>,
    checked: usize,
}

fn is_markdown(path: &str) -> bool {
    path.to_ascii_lowercase().ends_with(".md")
}

fn check(tree: &dyn Tree, files: &[String]) -> Report {
    let mut report = Report::default();
    // Anchors of every Markdown file read so far, by path.
    let mut anchors: HashMap<String, Option<Vec<String>>> = HashMap::new();
    let mut anchors_of = |path: &str| -> Option<Vec<String>> {
        anchors
            .entry(path.to_string())
            .or_insert_with(|| tree.read(path).map(|t| parse(&t).anchors))
            .clone()
    };
    for file in files {
        let Some(text) = tree.read(file) else {
            report.problems.push(format!("{file}: cannot be read"));
            continue;
        };
        let parsed = parse(&text);
        // This file's problems, by line.
        let mut problems: Vec<(usize, String)> = Vec::new();
        for r in &parsed.broken_refs {
            problems.push((
                r.line,
                format!(
                    "{file}:{}: link reference `[{}]` is not defined",
                    r.line, r.dest
                ),
            ));
        }
        for link in &parsed.links {
            let dest = link.dest.trim();
            if is_external(dest) {
                continue;
            }
            report.checked += 1;
            let problem = |reason: String| {
                (
                    link.line,
                    format!("{file}:{}: link `{dest}`: {reason}", link.line),
                )
            };
            if dest.is_empty() {
                problems.push(problem("empty destination".into()));
                continue;
            }
            let (path_part, fragment) = match dest.split_once('#') {
                Some((p, f)) => (p, Some(percent_decode(f))),
                None => (dest, None),
            };
            let path_part = path_part.split('?').next().unwrap_or("");
            let target = if path_part.is_empty() {
                file.clone()
            } else {
                match join(parent(file), &percent_decode(path_part)) {
                    Some(t) => t,
                    None => {
                        problems.push(problem("climbs out of the repository".into()));
                        continue;
                    }
                }
            };
            if !tree.exists(&target) {
                problems.push(problem(format!("`{target}` does not exist")));
                continue;
            }
            let Some(fragment) = fragment else { continue };
            if !is_markdown(&target) {
                // Anchors into other files (`#L10` of a source file) are GitHub's, not ours.
                continue;
            }
            match anchors_of(&target) {
                None => problems.push(problem(format!("`{target}` cannot be read"))),
                Some(list) if fragment.is_empty() || list.contains(&fragment) => {}
                Some(_) => problems.push(problem(format!(
                    "no heading of `{target}` has the anchor `#{fragment}`"
                ))),
            }
        }
        problems.sort_by_key(|(line, _)| *line);
        report.problems.extend(problems.into_iter().map(|(_, p)| p));
    }
    report
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repository root")
}

/// `README.md` and every `docs/*.md`, sorted.
fn doc_files(root: &Path) -> Vec<String> {
    let mut files = vec!["README.md".to_string()];
    let mut docs: Vec<String> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .map(|e| {
            e.expect("docs/ entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .filter(|name| is_markdown(name))
        .map(|name| format!("docs/{name}"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

#[test]
fn every_relative_link_in_readme_and_docs_resolves() {
    let root = repo_root();
    let files = doc_files(&root);
    assert!(
        files.len() > 10,
        "expected README.md and the docs/ pages, found {files:?}"
    );
    let report = check(&Disk(root), &files);
    assert!(
        report.problems.is_empty(),
        "{} broken link(s) in README.md and docs/*.md:\n{}",
        report.problems.len(),
        report.problems.join("\n")
    );
    // Not vacuous: the README alone links to more than a dozen pages.
    assert!(
        report.checked > 50,
        "only {} relative links found",
        report.checked
    );
}

#[test]
fn slugs_follow_githubs_rules() {
    assert_eq!(slug("The CLI"), "the-cli");
    assert_eq!(slug("run (the main job)"), "run-the-main-job");
    assert_eq!(
        slug("5-D ray classification (--accel ray5d[:key=value,...], issue #9)"),
        "5-d-ray-classification---accel-ray5dkeyvalue-issue-9"
    );
    assert_eq!(
        slug("Side by side: bunny, sponza, conference (issue #12's acceptance command)"),
        "side-by-side-bunny-sponza-conference-issue-12s-acceptance-command"
    );
    assert_eq!(
        slug("What each buys: \"skip what a scene doesn't need\""),
        "what-each-buys-skip-what-a-scene-doesnt-need"
    );
    assert_eq!(
        slug("snake_case and Möller–Trumbore"),
        "snake_case-and-möllertrumbore"
    );
    let mut s = Slugger::default();
    let got: Vec<String> = ["Notes", "Notes", "Notes-1", "Notes"]
        .iter()
        .map(|h| s.anchor(h))
        .collect();
    assert_eq!(got, ["notes", "notes-1", "notes-1-1", "notes-2"]);
}

#[test]
fn heading_anchors_use_the_rendered_text() {
    let parsed = parse(
        "# The kd-tree (`--accel kdtree[:key=value,...]`)\n\n## Speed against *Embree* (issue #8)\n\n\
         Setext heading\n---\n\n## Speed against Embree (issue #8)\n\n```md\n# not a heading\n```\n",
    );
    assert_eq!(
        parsed.anchors,
        [
            "the-kd-tree---accel-kdtreekeyvalue",
            "speed-against-embree-issue-8",
            "setext-heading",
            "speed-against-embree-issue-8-1",
        ]
    );
}

fn memory(files: &[(&str, &str)]) -> Memory {
    Memory(
        files
            .iter()
            .map(|(p, t)| (p.to_string(), t.to_string()))
            .collect(),
    )
}

#[test]
fn broken_links_and_anchors_are_reported_with_file_and_link() {
    let tree = memory(&[
        (
            "README.md",
            "# Title\n\
             \n\
             Good: [page](docs/a.md), [anchor](docs/a.md#second-part), [here](#title),\n\
             [folder](docs/), [script](scripts/x.sh), [web](https://example.invalid/nowhere.md),\n\
             [mail](mailto:someone@example.invalid), [reference][r], ![image](docs/pic.png).\n\
             \n\
             Broken: [missing](docs/missing.md) and\n\
             [bad anchor](docs/a.md#no-such-part), [bad local](#absent),\n\
             [undefined][nothing], [anchor in a script](scripts/x.sh#L3), [up](../outside.md).\n\
             \n\
             Not links: `[code](nowhere.md)` and\n\
             \n\
             ```\n\
             [block](nowhere-either.md)\n\
             ```\n\
             \n\
             [r]: docs/a.md#first-part\n",
        ),
        ("docs/a.md", "# First part\n\nText.\n\n## Second part\n"),
        ("docs/pic.png", ""),
        ("scripts/x.sh", "echo\n"),
    ]);
    let report = check(&tree, &["README.md".to_string(), "docs/a.md".to_string()]);
    assert_eq!(
        report.problems,
        [
            "README.md:7: link `docs/missing.md`: `docs/missing.md` does not exist",
            "README.md:8: link `docs/a.md#no-such-part`: no heading of `docs/a.md` has the anchor \
             `#no-such-part`",
            "README.md:8: link `#absent`: no heading of `README.md` has the anchor `#absent`",
            "README.md:9: link reference `[nothing]` is not defined",
            "README.md:9: link `../outside.md`: climbs out of the repository",
        ],
        "{:#?}",
        report.problems
    );
    // page, anchor, here, folder, script, reference, image, missing, bad anchor, bad local,
    // anchor in a script, up: twelve relative links; the web and mail links are not counted.
    assert_eq!(report.checked, 12);
}

#[test]
fn duplicate_headings_get_numbered_anchors() {
    let tree = memory(&[(
        "docs/p.md",
        "# Run\n\n## Run\n\n[second](#run-1) [third](#run-2)\n",
    )]);
    let report = check(&tree, &["docs/p.md".to_string()]);
    assert_eq!(
        report.problems,
        ["docs/p.md:5: link `#run-2`: no heading of `docs/p.md` has the anchor `#run-2`"]
    );
}
