//! The user guide's reference tables cannot drift from the code (issue 19): every scene key the
//! parser knows is in `docs/scenes.md` and every key there is known; every flag of every
//! command is in `docs/cli.md`'s row for it and every flag there exists; every entity path a run
//! logs is in `docs/telemetry.md` and every path there is logged by the code.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

fn read(file: &str) -> String {
    std::fs::read_to_string(file).expect("the guide page")
}

/// The rows of the first Markdown table whose header starts with `| first |`, as cells.
fn table_rows(page: &str, first: &str) -> Vec<Vec<String>> {
    let header = format!("| {first} |");
    page.lines()
        .skip_while(|line| !line.starts_with(&header))
        .skip(2)
        .take_while(|line| line.starts_with('|'))
        .map(|line| {
            line.trim_matches('|')
                .split(" | ")
                .map(|cell| cell.trim().to_owned())
                .collect()
        })
        .collect()
}

/// The `code` spans of a cell, in order.
fn spans(cell: &str) -> Vec<String> {
    cell.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect()
}

/// What the scene parser says of a one-table text that puts an unknown key in `table`: the
/// fields it expected there, or None when `table` is not a table of fields.
fn fields_of(header: &str) -> Option<Vec<String>> {
    let text = format!("{header}\nzz_probe = 1\n");
    let error = match dmp_ibvs::scene::parse(&text, Path::new("probe.toml")) {
        Ok(_) => return None,
        Err(e) => e.to_string(),
    };
    let expected = error.split("unknown field `zz_probe`, expected ").nth(1)?;
    Some(spans(expected))
}

/// Every leaf key of the scene files, dotted (`vision.trust.enabled`, `occluders.windows`).
fn parser_keys(prefix: &str, header: &str, keys: &mut BTreeSet<String>) {
    let fields = fields_of(header).unwrap_or_else(|| panic!("`{header}` is a table"));
    for field in fields {
        let path = if prefix.is_empty() {
            field.clone()
        } else {
            format!("{prefix}.{field}")
        };
        if fields_of(&format!("[{path}]")).is_some() {
            parser_keys(&path, &format!("[{path}]"), keys);
        } else if fields_of(&format!("[[{path}]]")).is_some() {
            parser_keys(&path, &format!("[[{path}]]"), keys);
        } else {
            keys.insert(path);
        }
    }
}

/// The keys the table names: the first span of a row gives the prefix (`dmp.alpha_v`: `dmp.`,
/// `[[obstacles]]`: `obstacles.`) for the bare names after it.
fn documented_keys(rows: &[Vec<String>]) -> BTreeSet<String> {
    let mut keys = BTreeSet::new();
    for row in rows {
        let names = spans(&row[0]);
        let mut prefix = String::new();
        for (i, name) in names.iter().enumerate() {
            if let Some(array) = name.strip_prefix("[[").and_then(|n| n.strip_suffix("]]")) {
                prefix = format!("{array}.");
                continue;
            }
            if i == 0 || name.contains('.') {
                prefix = name
                    .rsplit_once('.')
                    .map_or(String::new(), |(p, _)| format!("{p}."));
                keys.insert(name.clone());
            } else {
                keys.insert(format!("{prefix}{name}"));
            }
        }
    }
    keys
}

#[test]
fn every_scene_key_is_in_the_guide_and_every_documented_key_is_parsed() {
    let mut parsed = BTreeSet::new();
    parser_keys("", "", &mut parsed);
    let documented = documented_keys(&table_rows(&read("docs/scenes.md"), "key"));
    let undocumented: Vec<_> = parsed.difference(&documented).collect();
    let unknown: Vec<_> = documented.difference(&parsed).collect();
    assert!(
        undocumented.is_empty() && unknown.is_empty(),
        "docs/scenes.md misses {undocumented:?} and names keys the parser does not know: {unknown:?}"
    );
    assert!(
        parsed.len() > 80,
        "{} keys: the probe found too few",
        parsed.len()
    );
}

/// The long flags `dmp-ibvs SUBCOMMAND --help` lists (without `--help`), and each short flag's
/// long name.
fn flags_of(subcommand: &str) -> (BTreeSet<String>, Vec<(String, String)>) {
    let output = Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
        .args([subcommand, "--help"])
        .output()
        .expect("the binary");
    assert!(output.status.success(), "{subcommand} --help");
    let help = String::from_utf8_lossy(&output.stdout).into_owned();
    let long = |word: &str| {
        word.strip_prefix("--")
            .map(|flag| {
                flag.split(['=', '<', '[', ',', '.'])
                    .next()
                    .unwrap_or_default()
                    .to_owned()
            })
            .filter(|flag| !flag.is_empty() && flag != "help")
    };
    let flags = help.split_whitespace().filter_map(long).collect();
    let shorts = help
        .lines()
        .filter_map(|line| {
            let mut words = line.split_whitespace();
            let short = words
                .next()?
                .strip_suffix(',')?
                .strip_prefix('-')?
                .to_owned();
            Some((short, long(words.next()?)?))
        })
        .collect();
    (flags, shorts)
}

#[test]
fn every_flag_is_in_the_guide_and_every_documented_flag_exists() {
    let rows = table_rows(&read("docs/cli.md"), "command");
    let mut commands = 0;
    for row in rows {
        let usage = spans(&row[0]).join(" ");
        let Some(subcommand) = usage.split_whitespace().nth(1) else {
            continue;
        };
        commands += 1;
        let (actual, shorts) = flags_of(subcommand);
        let documented: BTreeSet<String> = usage
            .split(|c: char| c.is_whitespace() || c == '[' || c == ']' || c == '|')
            .filter_map(|word| match word.strip_prefix("--") {
                Some(flag) => Some(flag.to_owned()),
                None => shorts
                    .iter()
                    .find(|(short, _)| word.strip_prefix('-') == Some(short))
                    .map(|(_, long)| long.clone()),
            })
            .collect();
        assert_eq!(
            documented, actual,
            "docs/cli.md's row for `{subcommand}` against `dmp-ibvs {subcommand} --help`"
        );
    }
    assert_eq!(commands, 7, "a row per command");
}

/// The documented entity paths, `<name>` placeholders kept.
fn documented_paths() -> Vec<String> {
    let rows = table_rows(&read("docs/telemetry.md"), "entity path");
    let mut paths = Vec::new();
    for row in rows {
        let mut base = String::new();
        for span in spans(&row[0]) {
            match span.strip_prefix('/') {
                Some(leaf) => paths.push(format!("{base}/{leaf}")),
                None => {
                    base = span
                        .rsplit_once('/')
                        .map_or(String::new(), |(b, _)| b.to_owned());
                    paths.push(span);
                }
            }
        }
    }
    paths
}

/// Whether `path` is the blueprint's own (the recording carries the layout beside the data).
fn is_blueprint(path: &str) -> bool {
    [
        "container/",
        "view/",
        "viewport",
        "blueprint_panel",
        "selection_panel",
        "time_panel",
    ]
    .iter()
    .any(|root| path.starts_with(root))
}

/// Whether `path` is an instance of the documented `pattern` (`<x>` stands for one segment).
fn matches(pattern: &str, path: &str) -> bool {
    let (p, q): (Vec<_>, Vec<_>) = (pattern.split('/').collect(), path.split('/').collect());
    p.len() == q.len() && p.iter().zip(&q).all(|(a, b)| a.starts_with('<') || a == b)
}

#[test]
fn every_logged_entity_is_in_the_guide_and_every_documented_one_is_logged() {
    let documented = documented_paths();
    let scratch = tempfile::tempdir().expect("temp dir");
    let dir = scratch.path();
    let mut logged = BTreeSet::new();
    for scene in ["exp2", "exp3"] {
        let file = dir.join(format!("{scene}.rrd"));
        let status = Command::new(env!("CARGO_BIN_EXE_dmp-ibvs"))
            .args([
                "run",
                &format!("scenes/{scene}.toml"),
                "--duration",
                "20",
                "--save",
            ])
            .arg(&file)
            .output()
            .expect("the binary");
        assert!(file.exists(), "{scene}: {status:?}");
        logged.extend(crate::common::rows_per_entity(&file).into_keys());
    }
    let undocumented: Vec<_> = logged
        .iter()
        .filter(|path| !path.is_empty() && !path.starts_with("__"))
        .filter(|path| !is_blueprint(path))
        .filter(|path| !documented.iter().any(|pattern| matches(pattern, path)))
        .collect();
    assert!(
        undocumented.is_empty(),
        "docs/telemetry.md misses {undocumented:?}"
    );
    // What two runs do not log (the panel's actions, faults) is checked against the code: the
    // fixed part of each documented path is a string in src/telemetry.
    let code: String = [
        "src/telemetry.rs",
        "src/telemetry/static_scene.rs",
        "src/telemetry/robot.rs",
    ]
    .iter()
    .map(|f| read(f))
    .collect();
    let absent: Vec<_> = documented
        .iter()
        .filter(|pattern| {
            let fixed = pattern.split("/<").next().unwrap_or(pattern);
            let instance = documented
                .iter()
                .any(|other| other != *pattern && other.contains('<') && matches(other, pattern));
            !instance
                && !logged.iter().any(|path| matches(pattern, path))
                && !code.contains(&format!("\"{fixed}"))
        })
        .collect();
    assert!(absent.is_empty(), "documented but never logged: {absent:?}");
}
