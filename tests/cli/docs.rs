//! The guide cannot rot: every `deburr` command line in a `sh` block of README.md and docs/
//! parses with the binary's own clap definition, and every relative link points to a file that
//! exists (and, into a Markdown file, to one of its headings).

use clap::error::ErrorKind;
use std::path::{Path, PathBuf};

// The binary's command line, compiled here from its own source: the test parses with the very
// definition `deburr` runs (the library does not hold the command line).
#[allow(dead_code)]
#[path = "../../src/cli/mod.rs"]
mod cli;

/// The repository's root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every Markdown file under docs/, sorted.
fn guide_files() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("docs/ is readable") {
            let path = entry.expect("a docs/ entry").path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "md") {
                out.push(path);
            }
        }
    }
    let mut files = vec![root().join("README.md")];
    walk(&root().join("docs"), &mut files);
    files.sort();
    files
}

/// The file's name relative to the repository, for messages.
fn shown(path: &Path) -> String {
    path.strip_prefix(root())
        .unwrap_or(path)
        .display()
        .to_string()
}

/// The lines of every fenced `sh` (or `bash`) block, with their 1-based line numbers; a line
/// ending in `\` is joined with the next.
fn sh_lines(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut in_other = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(info) = trimmed.strip_prefix("```") {
            if in_sh || in_other {
                in_sh = false;
                in_other = false;
            } else if matches!(info.trim(), "sh" | "bash" | "shell") {
                in_sh = true;
            } else {
                in_other = true;
            }
            continue;
        }
        if !in_sh {
            continue;
        }
        let (n, mut joined) = pending.take().unwrap_or((i + 1, String::new()));
        joined.push_str(trimmed);
        match joined.strip_suffix('\\') {
            Some(head) => pending = Some((n, format!("{head} "))),
            None => out.push((n, joined)),
        }
    }
    out
}

/// Splits a shell line into words (single and double quotes, backslash escapes), stopping at
/// a comment or at the first operator that ends the command (`&`, `|`, `;`, `>`, `<`).
fn shell_words(line: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut in_word = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                for q in chars.by_ref() {
                    if q == '\'' {
                        break;
                    }
                    word.push(q);
                }
            }
            '"' => {
                in_word = true;
                while let Some(q) = chars.next() {
                    match q {
                        '"' => break,
                        '\\' => word.extend(chars.next()),
                        _ => word.push(q),
                    }
                }
            }
            '\\' => {
                in_word = true;
                word.extend(chars.next());
            }
            '#' if !in_word => break,
            '&' | '|' | ';' | '<' => break,
            // `2>file` and `>file` end the command's own words.
            '>' => {
                if word == "2" || word == "1" {
                    word.clear();
                    in_word = false;
                }
                break;
            }
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut word));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                word.push(c);
            }
        }
    }
    if in_word {
        words.push(word);
    }
    words
}

/// The arguments after `deburr` if the line runs deburr (`deburr ...`, `cargo run --release --
/// ...`, either after `VAR=value` assignments), else None.
fn deburr_args(line: &str) -> Option<Vec<String>> {
    let mut words = shell_words(line);
    let assignments = words
        .iter()
        .take_while(|w| {
            w.split_once('=').is_some_and(|(name, _)| {
                !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            })
        })
        .count();
    words.drain(..assignments);
    let skip = if words.first().is_some_and(|w| w == "deburr") {
        1
    } else if words.starts_with(&["cargo", "run", "--release", "--"].map(String::from)) {
        4
    } else {
        return None;
    };
    Some(words.split_off(skip))
}

#[test]
fn every_command_line_in_the_guide_parses() {
    let mut checked = 0;
    let mut failures = Vec::new();
    for file in guide_files() {
        let text = std::fs::read_to_string(&file).expect("a guide file is readable");
        for (line_no, line) in sh_lines(&text) {
            let Some(args) = deburr_args(&line) else {
                continue;
            };
            checked += 1;
            let argv = std::iter::once("deburr".to_string()).chain(args);
            let result = cli::parse(argv).map(|_| ()).or_else(|e| match e.kind() {
                // `deburr ... --help` and `--version` are command lines that parse.
                ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => Ok(()),
                _ => Err(e),
            });
            if let Err(e) = result {
                let first = e.to_string();
                let first = first.lines().next().unwrap_or_default().to_string();
                failures.push(format!("{}:{line_no}: `{line}`: {first}", shown(&file)));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {checked} command lines in the guide do not parse:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // The scan sees the guide's commands at all (the README's tour alone has more than these).
    assert!(checked >= 30, "only {checked} deburr command lines found");
}

/// The targets of the Markdown links and images in `text` (`[..](target)`), outside code
/// blocks and inline code, with their 1-based line numbers.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut in_code = false;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        if in_code {
            continue;
        }
        // Inline code spans are not links.
        let prose: String = line
            .split('`')
            .enumerate()
            .filter(|(k, _)| k % 2 == 0)
            .map(|(_, part)| part)
            .collect::<Vec<_>>()
            .join(" ");
        let mut rest = prose.as_str();
        while let Some(at) = rest.find("](") {
            rest = &rest[at + 2..];
            let Some(end) = rest.find(')') else {
                break;
            };
            let target = rest[..end].split_whitespace().next().unwrap_or_default();
            out.push((i + 1, target.to_string()));
            rest = &rest[end..];
        }
    }
    out
}

/// The anchors of a Markdown file's headings as GitHub makes them (lowercase, punctuation
/// dropped, spaces to hyphens, `-1`, `-2` ... on repeats), outside code blocks.
fn heading_anchors(text: &str) -> Vec<String> {
    let mut anchors: Vec<String> = Vec::new();
    let mut in_code = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code = !in_code;
            continue;
        }
        let Some(title) = line.strip_prefix('#') else {
            continue;
        };
        if in_code {
            continue;
        }
        let title = title.trim_start_matches('#');
        if !title.starts_with(' ') {
            continue;
        }
        let slug: String = title
            .trim()
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        let repeats = anchors
            .iter()
            .filter(|a| **a == slug || a.strip_prefix(&slug).is_some_and(is_repeat))
            .count();
        anchors.push(match repeats {
            0 => slug,
            n => format!("{slug}-{n}"),
        });
    }
    anchors
}

/// Whether `suffix` is the `-N` GitHub adds to a repeated heading's anchor.
fn is_repeat(suffix: &str) -> bool {
    suffix
        .strip_prefix('-')
        .is_some_and(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
}

#[test]
fn every_relative_link_in_the_guide_points_to_a_file() {
    let mut checked = 0;
    let mut broken = Vec::new();
    for file in guide_files() {
        let text = std::fs::read_to_string(&file).expect("a guide file is readable");
        let dir = file.parent().expect("a file has a folder");
        for (line_no, target) in link_targets(&text) {
            let external = ["http://", "https://", "mailto:"]
                .iter()
                .any(|scheme| target.starts_with(scheme));
            if external {
                continue;
            }
            checked += 1;
            let (path, anchor) = match target.split_once('#') {
                Some((path, anchor)) => (path, Some(anchor)),
                None => (target.as_str(), None),
            };
            let linked = if path.is_empty() {
                file.clone()
            } else {
                dir.join(path)
            };
            if !linked.exists() {
                broken.push(format!("{}:{line_no}: {target}", shown(&file)));
                continue;
            }
            // An anchor into a Markdown file must name one of its headings.
            if let Some(anchor) = anchor.filter(|_| linked.extension().is_some_and(|e| e == "md")) {
                let linked_text = std::fs::read_to_string(&linked).expect("a linked file reads");
                if !heading_anchors(&linked_text).iter().any(|a| a == anchor) {
                    broken.push(format!(
                        "{}:{line_no}: {target} (no such heading)",
                        shown(&file)
                    ));
                }
            }
        }
    }
    assert!(
        broken.is_empty(),
        "{} of {checked} relative links in the guide point nowhere:\n{}",
        broken.len(),
        broken.join("\n")
    );
    assert!(checked >= 10, "only {checked} relative links found");
}

#[test]
fn the_scanners_see_what_they_should() {
    let text = "x\n```sh\ndeburr plan --turns 2 \\\n  --dt 0.06 > out.txt   # a comment\n\
                A=1 deburr feed 30 &\ncargo test --workspace\n```\n```text\ndeburr nope\n```\n";
    let lines = sh_lines(text);
    let args: Vec<_> = lines.iter().filter_map(|(_, l)| deburr_args(l)).collect();
    assert_eq!(
        args,
        [
            vec!["plan", "--turns", "2", "--dt", "0.06"],
            vec!["feed", "30"]
        ]
    );
    assert_eq!(lines[0].0, 3);
    assert!(cli::parse(["deburr", "plan", "--no-such-flag"]).is_err());
    assert!(cli::parse(["deburr", "plan", "--turns", "2"]).is_ok());
    let links = link_targets("see [a](docs/a.md#x) and `[b](no.md)` ![c](img/c.png)\n");
    assert_eq!(
        links,
        [(1, "docs/a.md#x".to_string()), (1, "img/c.png".to_string())]
    );
    let headings =
        "# T\n## The controller's report (`--report FILE.json`)\n```sh\n# no\n```\n## T\n";
    assert_eq!(
        heading_anchors(headings),
        ["t", "the-controllers-report---report-filejson", "t-1"]
    );
}

/// The subcommands whose guide lines [`every_offline_command_in_the_guide_runs`] runs: the
/// ones that work on files alone. The others (demo, soak, planner, controller, robot-sim, feed,
/// monitor) need processes beside them and are run by the process tests (tests/stream,
/// tests/link); `reach-map` plans 75 placements (minutes in the test profile) and is run on a
/// small grid by tests/planning.
const OFFLINE: [&str; 4] = ["plan", "check", "plot", "config"];

/// Whether a guide line says, in its comment, that the command fails (`# exits 1: ...`).
fn says_it_fails(line: &str) -> bool {
    line.split_once('#')
        .is_some_and(|(_, comment)| comment.contains("exits 1"))
}

/// The files a command reads that are not there: its positional `.trj`/`.json`/`.mcap`/`.toml`
/// arguments and `--config`'s, relative to `dir`.
fn missing_inputs(args: &[String], dir: &Path) -> Vec<String> {
    let mut missing = Vec::new();
    let mut previous: Option<&str> = None;
    for a in args {
        let takes_value = previous.is_some_and(|p| p.starts_with('-') && p != "--config");
        let input = !a.starts_with('-')
            && !takes_value
            && [".trj", ".json", ".mcap", ".toml"]
                .iter()
                .any(|e| a.ends_with(e));
        if input && !dir.join(a).exists() {
            missing.push(a.clone());
        }
        previous = Some(a);
    }
    missing
}

#[test]
fn every_offline_command_in_the_guide_runs() {
    let mut ran = 0;
    let mut waiting_on_a_stream = Vec::new();
    let mut failures = Vec::new();
    for file in guide_files() {
        // Each page's commands run in order in a folder of their own, as a reader would run
        // them from the repository's root: the repository's inputs are there (linked), what
        // the commands write stays in the folder.
        let dir = std::env::temp_dir().join(format!(
            "deburr-guide-{}-{}",
            std::process::id(),
            shown(&file).replace('/', "_")
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("docs/img")).expect("a scratch folder");
        for linked in ["tests", "deploy", "examples"] {
            std::os::unix::fs::symlink(root().join(linked), dir.join(linked))
                .expect("a link to the repository");
        }
        let text = std::fs::read_to_string(&file).expect("a guide file is readable");
        for (line_no, line) in sh_lines(&text) {
            let Some(args) = deburr_args(&line) else {
                continue;
            };
            if !args.first().is_some_and(|s| OFFLINE.contains(&s.as_str())) {
                continue;
            }
            let missing = missing_inputs(&args, &dir);
            if !missing.is_empty() {
                // Made by a streaming command of the page (a demo's report, a recording).
                waiting_on_a_stream.push(format!(
                    "{}:{line_no}: {}",
                    shown(&file),
                    missing.join(", ")
                ));
                continue;
            }
            ran += 1;
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_deburr"))
                .args(&args)
                .current_dir(&dir)
                .output()
                .expect("deburr runs");
            let expected = if says_it_fails(&line) {
                Some(1)
            } else {
                Some(0)
            };
            if out.status.code() != expected {
                let stderr = String::from_utf8_lossy(&out.stderr);
                failures.push(format!(
                    "{}:{line_no}: `{line}` exited {:?}, the guide says {expected:?}: {}",
                    shown(&file),
                    out.status.code(),
                    stderr.lines().last().unwrap_or_default()
                ));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(
        failures.is_empty(),
        "{} of {ran} offline commands in the guide do not do what it says:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // Most of them run; the rest read what a stream writes (listed if this fails).
    assert!(
        ran >= 30 && waiting_on_a_stream.len() <= 10,
        "{ran} ran; waiting on a stream's files: {waiting_on_a_stream:#?}"
    );
}
