//! `--readme FILE`: replaces the text between `<!-- NAME:begin -->` and `<!-- NAME:end -->` in
//! a markdown file with a benchmark's latest tables, leaving the rest of the file as it is.

use std::path::Path;

/// Replaces the block `name` of `path` with `content` (written through a temporary file).
pub fn replace_block(path: &Path, name: &str, content: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("--readme {}: cannot read it: {e}", path.display()))?;
    let (begin, end) = (
        format!("<!-- {name}:begin -->"),
        format!("<!-- {name}:end -->"),
    );
    let (Some(b), Some(e)) = (text.find(&begin), text.find(&end)) else {
        return Err(format!(
            "--readme {}: no `{begin}` ... `{end}` block to replace; add the two lines where the tables go",
            path.display()
        ));
    };
    if e < b {
        return Err(format!(
            "--readme {}: `{end}` comes before `{begin}`",
            path.display()
        ));
    }
    let new = format!(
        "{}{begin}\n{}\n{}",
        &text[..b],
        content.trim_end(),
        &text[e..]
    );
    let partial = path.with_extension("md.partial");
    std::fs::write(&partial, new)
        .map_err(|e| format!("cannot write {}: {e}", partial.display()))?;
    std::fs::rename(&partial, path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    #[test]
    fn replaces_only_the_block() {
        let dir = std::env::temp_dir().join(format!("deburr-readme-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("R.md");
        std::fs::write(
            &p,
            "# A\nkeep\n<!-- x:begin -->\nold\n<!-- x:end -->\ntail\n",
        )
        .unwrap();
        super::replace_block(&p, "x", "new\n").unwrap();
        let got = std::fs::read_to_string(&p).unwrap();
        assert!(super::replace_block(&p, "y", "z").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(
            got,
            "# A\nkeep\n<!-- x:begin -->\nnew\n<!-- x:end -->\ntail\n"
        );
    }
}
