//! `deburr-wire-gen --check | --write`: checks (exit 1, naming each stale file) or rewrites the
//! generated wire files: `ipc/include/deburr_wire.h`, `ipc/python/deburr_wire.py` and
//! `ipc/golden/*.txt`, and the generated tables in `docs/controller-contract.md`.

use std::process::ExitCode;

fn main() -> ExitCode {
    let root = deburr_wire_gen::repo_root();
    let mode = std::env::args().nth(1);
    match mode.as_deref() {
        Some("--check") => match deburr_wire_gen::stale_files(&root) {
            Ok(stale) if stale.is_empty() => {
                println!("the generated wire files are up to date");
                ExitCode::SUCCESS
            }
            Ok(stale) => {
                for s in &stale {
                    eprintln!("stale: {s}");
                }
                eprintln!("run `cargo run -p deburr-wire-gen -- --write` and commit the result");
                ExitCode::FAILURE
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        },
        Some("--write") => {
            let files = match deburr_wire_gen::outputs(&root) {
                Ok(files) => files,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            };
            // Golden dumps of structs that no longer exist would mislead a mirror: remove them.
            if let Ok(stale) = deburr_wire_gen::stale_files(&root) {
                for s in stale {
                    if let Some((path, _)) = s.split_once(": no wire struct") {
                        let _ = std::fs::remove_file(root.join(path));
                        println!("removed {path}");
                    }
                }
            }
            for (path, content) in files {
                let full = root.join(&path);
                if let Some(dir) = full.parent() {
                    if let Err(e) = std::fs::create_dir_all(dir) {
                        eprintln!("error: cannot create {}: {e}", dir.display());
                        return ExitCode::FAILURE;
                    }
                }
                if let Err(e) = std::fs::write(&full, content) {
                    eprintln!("error: cannot write {path}: {e}");
                    return ExitCode::FAILURE;
                }
                println!("wrote {path}");
            }
            ExitCode::SUCCESS
        }
        other => {
            if let Some(arg) = other {
                eprintln!("error: unknown argument {arg:?}");
            }
            eprintln!("usage: deburr-wire-gen --check | --write");
            ExitCode::from(2)
        }
    }
}
