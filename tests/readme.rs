//! The README's examples run as written, and its links and the docs' links resolve.
//!
//! Convention: a fenced ```` ```sh ```` block that directly follows the line
//! `<!-- readme-test -->` (blank lines between are allowed) is run, one line at a time, in one
//! temporary directory, in order (a later line may read what an earlier one wrote). Every line
//! of such a block must start with `stir `; it runs through the built binary with arguments
//! split on spaces (no quoting, pipes or globs: a line that needs a shell is refused). An
//! argument starting with `scenarios/` is taken from the repository root. A trailing
//! `# comment` is not passed; when it holds `writes: F1 F2 …` (to its end), each `Fi` must exist
//! afterwards, relative to the temporary directory. Each line must exit with code 0 and print
//! something on standard output.
//!
//! Other ```` ```sh ```` blocks (cargo commands, runs of minutes) are shown, not run.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const MARKER: &str = "<!-- readme-test -->";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One example: its README line number (1-based), the command's words and the files it claims
/// to write.
#[derive(Debug, Clone, PartialEq)]
struct Example {
    line: usize,
    words: Vec<String>,
    writes: Vec<String>,
}

/// The examples of `text` (a README), or what is wrong with a marked block.
fn extract(text: &str) -> Result<Vec<Example>, String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trim() != MARKER {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < lines.len() && lines[j].trim().is_empty() {
            j += 1;
        }
        if j >= lines.len() || lines[j].trim() != "```sh" {
            return Err(format!(
                "line {}: {MARKER} is not followed by a ```sh block",
                i + 1
            ));
        }
        j += 1;
        let mut closed = false;
        while j < lines.len() {
            let line = lines[j];
            if line.trim() == "```" {
                closed = true;
                break;
            }
            if !line.trim().is_empty() {
                out.push(parse_line(line, j + 1)?);
            }
            j += 1;
        }
        if !closed {
            return Err(format!(
                "line {}: the marked ```sh block is not closed",
                i + 1
            ));
        }
        i = j + 1;
    }
    Ok(out)
}

fn parse_line(line: &str, number: usize) -> Result<Example, String> {
    let (command, comment) = match line.find(" #") {
        Some(k) => (&line[..k], &line[k + 2..]),
        None => (line, ""),
    };
    if let Some(c) = command.chars().find(|c| "|&;<>$`'\"(){}*?\\".contains(*c)) {
        return Err(format!(
            "line {number}: `{}` needs a shell ({c:?}); write it without one",
            command.trim()
        ));
    }
    let words: Vec<String> = command.split_whitespace().map(String::from).collect();
    if words.first().map(String::as_str) != Some("stir") || words.len() < 2 {
        return Err(format!(
            "line {number}: `{}` does not start with `stir <command>`",
            command.trim()
        ));
    }
    let writes = match comment.find("writes:") {
        Some(k) => comment[k + "writes:".len()..]
            .split_whitespace()
            .map(|w| w.trim_end_matches(',').to_string())
            .collect(),
        None => Vec::new(),
    };
    Ok(Example {
        line: number,
        words,
        writes,
    })
}

/// Run `examples` in order in `dir` through `binary`; the first failure, described.
fn run_all(binary: &Path, examples: &[Example], dir: &Path) -> Result<(), String> {
    for ex in examples {
        let args: Vec<String> = ex.words[1..]
            .iter()
            .map(|w| {
                if w.starts_with("scenarios/") {
                    repo().join(w).display().to_string()
                } else {
                    w.clone()
                }
            })
            .collect();
        let shown = ex.words.join(" ");
        let output = Command::new(binary)
            .args(&args)
            .current_dir(dir)
            .output()
            .map_err(|e| format!("README line {}: `{shown}` did not start: {e}", ex.line))?;
        if !output.status.success() {
            return Err(format!(
                "README line {}: `{shown}` exited with {:?}\n{}",
                ex.line,
                output.status.code(),
                String::from_utf8_lossy(&output.stderr)
            ));
        }
        if output.stdout.iter().all(u8::is_ascii_whitespace) {
            return Err(format!(
                "README line {}: `{shown}` printed nothing",
                ex.line
            ));
        }
        for f in &ex.writes {
            if !dir.join(f).is_file() {
                return Err(format!(
                    "README line {}: `{shown}` claims to write {f}, which does not exist",
                    ex.line
                ));
            }
        }
    }
    Ok(())
}

fn readme() -> String {
    fs::read_to_string(repo().join("README.md")).unwrap()
}

#[test]
fn every_marked_readme_example_runs_as_written() {
    let examples = extract(&readme()).unwrap();
    assert!(
        examples.len() >= 9,
        "only {} marked examples",
        examples.len()
    );
    let dir = tempfile::tempdir().unwrap();
    let binary = Path::new(env!("CARGO_BIN_EXE_stir"));
    if let Err(e) = run_all(binary, &examples, dir.path()) {
        panic!("{e}");
    }
}

/// The commands `stir --help` lists (without `help`).
fn commands_of_the_binary() -> BTreeSet<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_stir"))
        .arg("--help")
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    text.split("Commands:")
        .nth(1)
        .unwrap()
        .split("Options:")
        .next()
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(String::from)
        .collect()
}

#[test]
fn the_tour_has_a_run_example_of_every_command() {
    let examples = extract(&readme()).unwrap();
    let shown: BTreeSet<String> = examples.iter().map(|e| e.words[1].clone()).collect();
    let all = commands_of_the_binary();
    assert!(all.len() >= 9, "{all:?}");
    let missing: Vec<_> = all.difference(&shown).collect();
    assert!(missing.is_empty(), "no run example of {missing:?}");
}

/// The runner detects a failing command, a silent one and a missing file, and the extractor
/// refuses lines that need a shell or are not `stir` commands.
#[test]
fn the_runner_and_the_extractor_can_fail() {
    let binary = Path::new(env!("CARGO_BIN_EXE_stir"));
    let dir = tempfile::tempdir().unwrap();
    let block = |body: &str| format!("text\n\n{MARKER}\n\n```sh\n{body}\n```\nmore\n");

    let bad_flag = extract(&block("stir drr --lambda -3 --samples 1e4")).unwrap();
    assert_eq!(bad_flag.len(), 1);
    assert_eq!(bad_flag[0].line, 6);
    let e = run_all(binary, &bad_flag, dir.path()).unwrap_err();
    assert!(e.contains("exited with Some(2)"), "{e}");

    let missing = extract(&block(
        "stir pass --beta 0 --rho 1   # about 0.01 s; writes: pass.csv",
    ))
    .unwrap();
    assert_eq!(missing[0].writes, vec!["pass.csv".to_string()]);
    let e = run_all(binary, &missing, dir.path()).unwrap_err();
    assert!(e.contains("claims to write pass.csv"), "{e}");

    let fine = extract(&block("stir pass --beta 0 --rho 1")).unwrap();
    run_all(binary, &fine, dir.path()).unwrap();

    assert!(extract(&block("stir drr | head")).is_err());
    assert!(extract(&block("cargo run --release")).is_err());
    assert!(extract(&format!("{MARKER}\n```toml\nx = 1\n```\n")).is_err());
    assert!(extract(&format!("{MARKER}\n```sh\nstir selfcheck\n")).is_err());
    assert!(extract("```sh\nstir drr | head\n```\n").unwrap().is_empty());
}

/// The relative link targets of the Markdown `text`: `](target)` with no scheme, split into
/// the path (empty for a link within the page) and the `#fragment` (if any).
fn links_with_fragments(text: &str) -> Vec<(String, Option<String>)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(k) = rest.find("](") {
        rest = &rest[k + 2..];
        let Some(end) = rest.find(')') else { break };
        let target = rest[..end].trim();
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let mut parts = target.splitn(2, '#');
        let path = parts.next().unwrap().to_string();
        out.push((path, parts.next().map(String::from)));
    }
    out
}

/// The relative link paths of `text` (links within the page left out).
fn links(text: &str) -> Vec<String> {
    links_with_fragments(text)
        .into_iter()
        .map(|(p, _)| p)
        .filter(|p| !p.is_empty())
        .collect()
}

/// The anchors GitHub makes of the headings of `text`: lower case, letters, digits, `-` and
/// `_` kept, spaces to `-`, everything else dropped; fenced code left out.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let title = line.trim_start_matches('#').trim();
        let slug: String = title
            .chars()
            .flat_map(char::to_lowercase)
            .filter_map(|c| match c {
                ' ' => Some('-'),
                '-' | '_' => Some(c),
                c if c.is_alphanumeric() => Some(c),
                _ => None,
            })
            .collect();
        out.insert(slug);
    }
    out
}

fn markdown_files() -> Vec<PathBuf> {
    let mut files = vec![repo().join("README.md")];
    for entry in fs::read_dir(repo().join("docs")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "md") {
            files.push(p);
        }
    }
    files.sort();
    files
}

#[test]
fn every_link_of_the_readme_and_the_docs_resolves_inside_the_repository() {
    let root = repo().canonicalize().unwrap();
    let mut bad = Vec::new();
    for file in markdown_files() {
        let text = fs::read_to_string(&file).unwrap();
        let base = file.parent().unwrap();
        for (target, fragment) in links_with_fragments(&text) {
            let p = if target.is_empty() {
                file.clone()
            } else {
                base.join(&target)
            };
            match p.canonicalize() {
                Ok(c) if c.starts_with(&root) => {
                    let is_md = c.extension().is_some_and(|e| e == "md");
                    if let (Some(f), true) = (&fragment, is_md) {
                        let page = fs::read_to_string(&c).unwrap();
                        if !anchors(&page).contains(f) {
                            bad.push(format!(
                                "{}: {target}#{f} (no such heading)",
                                file.display()
                            ));
                        }
                    }
                }
                _ => bad.push(format!("{}: {target}", file.display())),
            }
        }
        // Paths written out in backticks, the way these files name each other.
        for word in text.split('`') {
            if word.starts_with("docs/") && word.ends_with(".md") && !repo().join(word).is_file() {
                bad.push(format!("{}: `{word}`", file.display()));
            }
        }
        if text.contains("../shared") {
            bad.push(format!("{}: names ../shared", file.display()));
        }
    }
    assert!(bad.is_empty(), "links that do not resolve: {bad:#?}");
}

#[test]
fn anchors_are_made_as_github_makes_them() {
    let a = anchors(
        "# Scenarios in `scenarios/`\n## Dependencies and why\n```sh\n# not a heading\n```\n",
    );
    assert!(a.contains("scenarios-in-scenarios"), "{a:?}");
    assert!(a.contains("dependencies-and-why"), "{a:?}");
    assert_eq!(a.len(), 2, "{a:?}");
}

#[test]
fn the_readme_links_every_docs_page() {
    let text = readme();
    let linked: BTreeSet<String> = links(&text).into_iter().collect();
    let mut missing = Vec::new();
    for file in markdown_files().iter().skip(1) {
        let name = format!("docs/{}", file.file_name().unwrap().to_string_lossy());
        if !linked.contains(&name) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "docs pages the README does not link: {missing:?}"
    );
}

#[test]
fn the_scenes_page_names_every_scenario() {
    let scenes = fs::read_to_string(repo().join("docs/scenes.md")).unwrap();
    let mut missing = Vec::new();
    for entry in fs::read_dir(repo().join("scenarios")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if !scenes.contains(&format!("`{name}`")) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "docs/scenes.md does not list {missing:?}"
    );
}

#[test]
fn the_readme_states_the_test_command_that_ci_runs() {
    let ci = fs::read_to_string(repo().join(".ci/run")).unwrap();
    // The README's test command is `scripts/test-all` (the Rust suite, then the Python one);
    // `.ci/run` runs exactly it, and it runs `cargo test --release` first.
    assert!(ci.lines().any(|l| l.trim() == "scripts/test-all"), "{ci}");
    assert!(
        readme().contains("\nscripts/test-all "),
        "README's test command"
    );
    let all = fs::read_to_string(repo().join("scripts/test-all")).unwrap();
    assert!(
        all.lines().any(|l| l.trim() == "cargo test --release"),
        "{all}"
    );
}
