//! `deploy/`: the systemd units pass `systemd-analyze verify` and carry the settings the
//! real-time set-up relies on, the install script installs (and in `--dry-run` only prints),
//! the shipped job config is `deburr config`'s output, and the shipped iceoryx2.toml is one that
//! iceoryx2 0.10 reads, key for key, and runs a real service with.

use deburr::config::JobConfig;
use deburr::job::JobSpec;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const UNITS: [&str; 3] = [
    "deburr-controller.service",
    "deburr-planner.service",
    "deburr-cpu-dma-latency.service",
];

fn deploy() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy")
}

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_deburr")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn has_program(name: &str) -> bool {
    Command::new(name).arg("--version").output().is_ok()
}

fn shown(out: &Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `key -> values` of a unit's `[Service]`/`[Unit]` lines (comments dropped).
fn unit_settings(text: &str) -> BTreeMap<String, Vec<String>> {
    let mut map: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut section = String::new();
    for line in text.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        if line.starts_with('[') {
            section = line.trim_matches(|c| c == '[' || c == ']').to_string();
            continue;
        }
        let (k, v) = line.split_once('=').expect("key=value");
        map.entry(format!("{section}.{}", k.trim()))
            .or_default()
            .push(v.trim().to_string());
    }
    map
}

fn one<'a>(m: &'a BTreeMap<String, Vec<String>>, key: &str) -> &'a str {
    match m.get(key).map(Vec::as_slice) {
        Some([v]) => v,
        other => panic!("{key}: expected one value, found {other:?}"),
    }
}

/// Copies of the units with ExecStart pointing at the built binary, in a temporary folder.
fn units_with_real_binary(dir: &Path) -> Vec<PathBuf> {
    UNITS
        .iter()
        .map(|u| {
            let text = read(&deploy().join("systemd").join(u));
            let path = dir.join(u);
            std::fs::write(&path, text.replace("/usr/local/bin/deburr", exe())).unwrap();
            path
        })
        .collect()
}

fn analyze_verify(units: &[PathBuf]) -> Output {
    Command::new("systemd-analyze")
        .arg("verify")
        .arg("--man=no")
        .args(units)
        .output()
        .expect("run systemd-analyze")
}

#[test]
#[ignore = "needs systemd-analyze (Debian package systemd); .ci/run installs it and runs this"]
fn units_pass_systemd_analyze_verify() {
    assert!(
        has_program("systemd-analyze"),
        "systemd-analyze is not installed (Debian package: systemd), so the units cannot be verified"
    );
    let dir = tempfile::tempdir().unwrap();
    let units = units_with_real_binary(dir.path());
    let out = analyze_verify(&units);
    let complaints: Vec<&str> = std::str::from_utf8(&out.stderr)
        .unwrap()
        .lines()
        .filter(|l| l.contains("deburr"))
        .collect();
    assert!(
        out.status.success() && complaints.is_empty(),
        "{}",
        shown(&out)
    );

    // The check can fail: a misspelt setting is reported against our file.
    let broken = dir.path().join("deburr-planner.service");
    let text = read(&broken).replace("RemoveIPC=no", "RemoveIPc=no");
    std::fs::write(&broken, text).unwrap();
    let out = analyze_verify(&units);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("RemoveIPc"), "{}", shown(&out));
}

#[test]
fn units_carry_the_real_time_settings() {
    let unit = |name: &str| unit_settings(&read(&deploy().join("systemd").join(name)));
    let c = unit("deburr-controller.service");
    let p = unit("deburr-planner.service");
    for (name, u) in [("controller", &c), ("planner", &p)] {
        assert_eq!(one(u, "Service.Restart"), "on-failure", "{name}");
        assert_eq!(one(u, "Service.RemoveIPC"), "no", "{name}");
        assert_eq!(one(u, "Service.CPUSchedulingPolicy"), "fifo", "{name}");
        assert_eq!(one(u, "Service.LimitMEMLOCK"), "infinity", "{name}");
        assert_eq!(one(u, "Service.User"), "deburr", "{name}");
        assert_eq!(one(u, "Service.Group"), "deburr", "{name}");
        assert_eq!(
            one(u, "Service.EnvironmentFile"),
            "/etc/deburr/deburr.env",
            "{name}"
        );
        let exec = one(u, "Service.ExecStart");
        assert!(
            exec.starts_with(&format!(
                "/usr/local/bin/deburr {name} --config /etc/deburr/job.toml"
            )),
            "{exec}"
        );
        for key in [
            "Service.PrivateTmp",
            "Service.PrivateDevices",
            "Service.DynamicUser",
        ] {
            assert!(
                !u.contains_key(key),
                "{name}: {key} would hide /dev/shm or imply RemoveIPC"
            );
        }
    }
    let prio = |u: &BTreeMap<String, Vec<String>>| -> u32 {
        one(u, "Service.CPUSchedulingPriority").parse().unwrap()
    };
    assert!(prio(&c) > prio(&p), "the controller runs above the planner");
    assert!(
        prio(&c) < 50,
        "below the kernel's threaded interrupts (FIFO 50)"
    );
    assert_eq!(one(&c, "Service.CPUAffinity"), "1");
    assert_eq!(one(&p, "Service.CPUAffinity"), "0");
    // --rt repeats the unit's priority and CPU for the tick thread; they must agree.
    let exec = one(&c, "Service.ExecStart");
    for arg in [
        "--rt ".to_string(),
        format!("--rt-priority {} ", prio(&c)),
        format!("--rt-cpu {} ", one(&c, "Service.CPUAffinity")),
        "--report /var/lib/deburr/report.json".to_string(),
    ] {
        assert!(exec.contains(&arg), "{exec} lacks {arg}");
    }
    assert_eq!(
        one(&c, "Service.LimitRTPRIO").parse::<u32>().unwrap(),
        prio(&c)
    );
    assert_eq!(one(&c, "Service.StateDirectory"), "deburr");
    // The planner starts after the controller and pulls it in.
    assert_eq!(one(&p, "Unit.After"), "deburr-controller.service");
    assert_eq!(one(&p, "Unit.Wants"), "deburr-controller.service");
}

#[test]
fn every_variable_the_units_use_is_in_the_environment_file() {
    let env = read(&deploy().join("deburr.env"));
    let mut defined = Vec::new();
    for line in env.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (k, _) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("not KEY=VALUE: {line}"));
        assert!(
            !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
            "{line}"
        );
        defined.push(k.to_string());
    }
    assert!(defined.contains(&"RUST_LOG".to_string()));
    for unit in &UNITS[..2] {
        let text = read(&deploy().join("systemd").join(unit));
        let exec = one(&unit_settings(&text), "Service.ExecStart").to_string();
        for word in exec.split_whitespace().filter(|w| w.starts_with('$')) {
            let var = word
                .trim_start_matches('$')
                .trim_matches(|c| c == '{' || c == '}');
            assert!(
                defined.iter().any(|d| d == var),
                "{unit}: ${var} is not in deburr.env"
            );
        }
    }
}

fn install(args: &[&str]) -> Output {
    Command::new("bash")
        .arg(deploy().join("install.sh"))
        .args(args)
        .output()
        .expect("run install.sh")
}

/// Every file below `dir`, relative, sorted.
fn files_below(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

const INSTALLED: [(&str, &str); 11] = [
    ("etc/deburr/deburr.env", "deburr.env"),
    ("etc/deburr/iceoryx2.toml", "iceoryx2.toml"),
    ("etc/deburr/job.toml", "job.toml"),
    ("etc/deburr/robots/m16ib.toml", "robots/m16ib.toml"),
    ("etc/deburr/robots/m16ib20.toml", "robots/m16ib20.toml"),
    (
        "etc/systemd/system/deburr-controller.service",
        "systemd/deburr-controller.service",
    ),
    (
        "etc/systemd/system/deburr-cpu-dma-latency.service",
        "systemd/deburr-cpu-dma-latency.service",
    ),
    (
        "etc/systemd/system/deburr-planner.service",
        "systemd/deburr-planner.service",
    ),
    ("etc/tmpfiles.d/deburr.conf", "tmpfiles.d/deburr.conf"),
    ("usr/local/bin/deburr", ""),
    ("usr/local/share/doc/deburr/README.md", "README.md"),
];

#[test]
fn install_dry_run_prints_every_action_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let prefix = dir.path().join("image");
    let out = install(&[
        "--dry-run",
        "--prefix",
        prefix.to_str().unwrap(),
        "--binary",
        exe(),
    ]);
    assert!(out.status.success(), "{}", shown(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    for (dest, _) in INSTALLED {
        let target = prefix.join(dest);
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with("+ install") && l.ends_with(&target.display().to_string())),
            "no action for {dest}:\n{stdout}"
        );
    }
    assert!(stdout.contains("skipping the user deburr"), "{stdout}");
    assert!(!stdout.contains("+ systemctl"), "{stdout}");
    assert!(!prefix.exists(), "--dry-run created {}", prefix.display());
    assert!(files_below(dir.path()).is_empty());

    // On the host itself (prefix /) the dry run names the host actions and still changes nothing.
    let before: Vec<bool> = INSTALLED
        .iter()
        .map(|(d, _)| Path::new("/").join(d).exists())
        .collect();
    let out = install(&["--dry-run", "--binary", exe()]);
    assert!(out.status.success(), "{}", shown(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("+ install -m 0755"), "{stdout}");
    assert!(stdout.contains(" /usr/local/bin/deburr"), "{stdout}");
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        assert!(
            stdout.contains("+ useradd --system") || stdout.contains("user deburr exists"),
            "{stdout}"
        );
        assert!(stdout.contains("systemd-tmpfiles"), "{stdout}");
        assert!(stdout.contains("daemon-reload"), "{stdout}");
    } else {
        assert!(stdout.contains("not root: skipping"), "{stdout}");
    }
    let after: Vec<bool> = INSTALLED
        .iter()
        .map(|(d, _)| Path::new("/").join(d).exists())
        .collect();
    assert_eq!(before, after, "--dry-run changed the host");
}

#[test]
fn install_into_a_prefix_puts_every_file_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let prefix = dir.path().join("image");
    let out = install(&["--prefix", prefix.to_str().unwrap(), "--binary", exe()]);
    assert!(out.status.success(), "{}", shown(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("skipping the user deburr"), "{stdout}");
    let expected: Vec<String> = INSTALLED.iter().map(|(d, _)| d.to_string()).collect();
    assert_eq!(files_below(&prefix), expected);
    for (dest, src) in INSTALLED {
        let installed = std::fs::read(prefix.join(dest)).unwrap();
        let source = if src.is_empty() {
            std::fs::read(exe()).unwrap()
        } else {
            std::fs::read(deploy().join(src)).unwrap()
        };
        assert!(installed == source, "{dest} differs from its source");
    }

    // The installed binary runs, and reads the installed config with its iceoryx2 config.
    let bin = prefix.join("usr/local/bin/deburr");
    let v = Command::new(&bin).arg("--version").output().unwrap();
    assert!(v.status.success(), "{}", shown(&v));
    assert_eq!(
        String::from_utf8_lossy(&v.stdout).trim(),
        format!("deburr {}", env!("CARGO_PKG_VERSION"))
    );
    let job = prefix.join("etc/deburr/job.toml");
    let check = Command::new(&bin)
        .args(["config", "--check"])
        .arg(&job)
        .output()
        .unwrap();
    assert!(check.status.success(), "{}", shown(&check));
    let cfg = JobConfig::from_file(&job).unwrap();
    assert_eq!(
        cfg.stream.iox_config.as_deref(),
        Some(prefix.join("etc/deburr/iceoryx2.toml").as_path())
    );

    // Again: the same files, nothing beside them. After an edit: the edit is kept.
    let out = install(&["--prefix", prefix.to_str().unwrap(), "--binary", exe()]);
    assert!(out.status.success(), "{}", shown(&out));
    assert_eq!(files_below(&prefix), expected);
    let edited = "# edited on the cell\n[stream]\nperiod_ms = 8\n";
    std::fs::write(&job, edited).unwrap();
    let out = install(&["--prefix", prefix.to_str().unwrap(), "--binary", exe()]);
    assert!(out.status.success(), "{}", shown(&out));
    assert_eq!(read(&job), edited);
    assert_eq!(
        read(&job.with_extension("toml.new")),
        read(&deploy().join("job.toml"))
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("keeping the edited"));
}

#[test]
fn install_refuses_bad_arguments_and_a_missing_binary() {
    let dir = tempfile::tempdir().unwrap();
    let prefix = dir.path().join("image");
    let p = prefix.to_str().unwrap();
    let out = install(&["--prefix", p, "--binary", "/nonexistent/deburr"]);
    assert_eq!(out.status.code(), Some(2), "{}", shown(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/deburr"));
    let out = install(&["--prefix", p, "--bogus"]);
    assert_eq!(out.status.code(), Some(2), "{}", shown(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bogus"));
    assert!(!prefix.exists());
    let out = install(&["--help"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--dry-run"));
}

#[test]
fn install_script_is_valid_bash() {
    let script = deploy().join("install.sh");
    let syntax = Command::new("bash")
        .arg("-n")
        .arg(&script)
        .output()
        .unwrap();
    assert!(syntax.status.success(), "{}", shown(&syntax));
}

#[test]
#[ignore = "needs shellcheck (Debian package shellcheck); .ci/run installs it and runs this"]
fn install_script_is_shellcheck_clean() {
    let script = deploy().join("install.sh");
    assert!(
        has_program("shellcheck"),
        "shellcheck is not installed (Debian package: shellcheck), so the script cannot be linted"
    );
    let out = Command::new("shellcheck").arg(&script).output().unwrap();
    assert!(out.status.success(), "{}", shown(&out));
}

#[test]
fn the_shipped_job_config_is_deburr_configs_output_and_the_default_job() {
    let shipped = deploy().join("job.toml");
    let out = Command::new(exe())
        .args(["config", "--print-default", "--iox-config", "iceoryx2.toml"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", shown(&out));
    assert!(
        String::from_utf8_lossy(&out.stdout) == read(&shipped),
        "deploy/job.toml is not the output of `deburr config --print-default --iox-config iceoryx2.toml`; regenerate it with `-o deploy/job.toml`"
    );
    let cfg = JobConfig::from_file(&shipped).unwrap();
    assert_eq!(cfg.job_spec(), JobSpec::default());
    assert_eq!(cfg.robot, None);
    let default = JobConfig::default();
    assert_eq!(cfg.stream.period_ms, default.stream.period_ms);
    assert_eq!(cfg.stream.lookahead, default.stream.lookahead);
    assert_eq!(cfg.stream.service, default.stream.service);
    assert_eq!(
        cfg.stream.iox_config.as_deref(),
        Some(deploy().join("iceoryx2.toml").as_path())
    );
}

/// Every dotted key of a TOML table, with the type of its value.
fn keys(table: &toml::Table, prefix: &str, out: &mut BTreeMap<String, &'static str>) {
    for (k, v) in table {
        let key = format!("{prefix}{k}");
        match v {
            toml::Value::Table(t) => keys(t, &format!("{key}."), out),
            other => {
                out.insert(key, other.type_str());
            }
        }
    }
}

#[test]
fn the_iceoryx2_config_has_only_keys_iceoryx2_knows() {
    let shipped: toml::Table = toml::from_str(&read(&deploy().join("iceoryx2.toml"))).unwrap();
    let known: toml::Table =
        toml::from_str(&toml::to_string(&iceoryx2::config::Config::default()).unwrap()).unwrap();
    let (mut ours, mut theirs) = (BTreeMap::new(), BTreeMap::new());
    keys(&shipped, "", &mut ours);
    keys(&known, "", &mut theirs);
    for (key, ty) in &ours {
        // iceoryx2 ignores unknown keys silently, so a misspelt one would change nothing.
        assert_eq!(
            theirs.get(key),
            Some(ty),
            "{key} is not an iceoryx2 0.10 setting of that type"
        );
    }
    assert_eq!(shipped["global"]["prefix"].as_str(), Some("deburr_"));
    let root = shipped["global"]["root-path"].as_str().unwrap();
    // The root path lives in the folder the tmpfiles.d entry creates for the user deburr.
    let tmpfiles = read(&deploy().join("tmpfiles.d/deburr.conf"));
    let entry = tmpfiles
        .lines()
        .find(|l| l.starts_with("d "))
        .expect("a d line");
    let fields: Vec<&str> = entry.split_whitespace().collect();
    assert_eq!(fields[3..5], ["deburr", "deburr"], "{entry}");
    assert!(
        root.starts_with(&format!("{}/", fields[1])),
        "{root} is not under {}",
        fields[1]
    );
}

#[test]
fn the_iceoryx2_config_runs_a_real_service() {
    // The shipped file with only the root path moved into a temporary folder and a prefix of
    // this test's own, read by deburr-ipc as the processes read it.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("run/deburr/iceoryx2");
    let text = read(&deploy().join("iceoryx2.toml")).replace(
        "root-path = \"/run/deburr/iceoryx2/\"",
        &format!("root-path = \"{}/\"", root.display()),
    );
    assert!(text.contains(&root.display().to_string()));
    let file = dir.path().join("iceoryx2.toml");
    std::fs::write(&file, text).unwrap();
    let config = deburr_ipc::build_config(Some(&file), Some("deburr_deploy_test_")).unwrap();
    let node = deburr_ipc::create_node(&config, "deploy-test").unwrap();
    let ns = deburr_ipc::Namespace::new(&format!("deploy/test{}", std::process::id())).unwrap();
    let service =
        deburr_ipc::open_setpoint_service(&node, &ns, 4, deburr_ipc::Role::Controller).unwrap();
    let subscriber = service.subscriber().unwrap();
    assert_eq!(subscriber.buffer_size(), 4);
    assert!(
        root.join("services").is_dir() && root.join("nodes").is_dir(),
        "iceoryx2 did not use the root path: {:?}",
        files_below(dir.path())
    );
    drop(subscriber);
    drop(service);
    drop(node);
}

#[test]
fn the_readme_explains_every_report_field() {
    let readme = read(&deploy().join("README.md"));
    for field in [
        "consumed",
        "first_seq",
        "last_seq",
        "underruns",
        "duplicates",
        "rejected",
        "gaps",
        "finished",
        "period_ns",
        "solve_ns",
        "tick_lateness_ns",
        "age_ns",
        "p999",
    ] {
        assert!(
            readme.contains(&format!("`{field}`"))
                || readme.contains(&format!("`histograms.{field}`")),
            "README.md lacks {field}"
        );
    }
    for topic in [
        "isolcpus",
        "nohz_full",
        "rcu_nocbs",
        "AllowedCPUs",
        "cpu_dma_latency",
        "RemoveIPC",
        "ps -eLo pid",
        "LimitMEMLOCK",
        "deburr soak",
        "--ignored soak",
    ] {
        assert!(readme.contains(topic), "README.md lacks {topic}");
    }
}
