//! `cair serve --config FILE`: the server's settings in a TOML file, one key per flag.
//!
//! A key is a `cair serve` flag without its leading `--` (`hub-port = 5000`, `no-voice = true`,
//! `policy = "BS"`; `_` may stand for `-`). A string or number is the flag's value, `true` sets a
//! switch on and `false` off (`--no-voice=false`, which also overrides its variable), an array is one value with its items comma-separated. The file's settings come first on
//! the command line, so a flag given there (or its `CAIR_*` environment variable, which clap reads
//! only when the flag is absent) is overridden by the command line: command line > file >
//! environment > default.
//!
//! The file is read once, before clap parses; an unknown key, a table or a date is an error naming
//! the file, the line and the key.

use std::ffi::OsString;
use std::path::Path;

/// Largest configuration file read (a server's settings are a few hundred bytes).
pub const MAX_CONFIG_BYTES: u64 = 64 * 1024;

/// The `serve` command line with the file's settings put in: `args` as the process got them
/// (program name first); unchanged unless the subcommand is `serve` and `--config FILE` (or
/// `--config=FILE`) is among its flags, which is then taken out. `known_flags` are the long names
/// of `serve`'s flags.
pub fn expand_serve_args(
    args: Vec<OsString>,
    known_flags: &[&str],
) -> Result<Vec<OsString>, String> {
    if args.get(1).is_none_or(|a| a != "serve") {
        return Ok(args);
    }
    let mut rest = Vec::with_capacity(args.len());
    let mut file = None;
    let mut iter = args.into_iter();
    let (program, serve) = (iter.next(), iter.next());
    while let Some(arg) = iter.next() {
        if arg == "--" {
            rest.push(arg);
            rest.extend(iter.by_ref());
            break;
        }
        if arg == "--config" {
            file = Some(
                iter.next()
                    .ok_or("--config needs a file: --config FILE")?
                    .into(),
            );
        } else if let Some(path) = arg.to_str().and_then(|a| a.strip_prefix("--config=")) {
            file = Some(std::path::PathBuf::from(path));
        } else {
            rest.push(arg);
        }
    }
    let mut expanded: Vec<OsString> = program.into_iter().chain(serve).collect();
    if let Some(file) = file {
        let text = read_bounded(&file)?;
        let flags = flags_from_toml(&text, known_flags)
            .map_err(|e| format!("config file {}: {e}", file.display()))?;
        expanded.extend(flags.into_iter().map(OsString::from));
    }
    expanded.extend(rest);
    Ok(expanded)
}

fn read_bounded(path: &Path) -> Result<String, String> {
    use service_kit::files::{CappedReadError, read_text_capped};
    let name = path.display();
    read_text_capped(path, MAX_CONFIG_BYTES).map_err(|e| match e {
        CappedReadError::TooLarge { .. } => format!(
            "config file {name}: more than the {MAX_CONFIG_BYTES} bytes a configuration may have"
        ),
        other => format!("config file {name}: {other}"),
    })
}

/// The flags a configuration file's text stands for, by key (each key is one flag, so the order
/// does not matter).
pub fn flags_from_toml(text: &str, known_flags: &[&str]) -> Result<Vec<String>, String> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let line = e
            .span()
            .map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
        match line {
            Some(line) => format!("line {line}: {}", e.message()),
            None => e.message().to_owned(),
        }
    })?;
    let mut flags = Vec::new();
    let mut seen: Vec<(String, &str)> = Vec::new();
    for (key, value) in &table {
        let flag = key.replace('_', "-");
        let at = || match line_of(text, key) {
            Some(line) => format!("line {line}: `{key}`"),
            None => format!("`{key}`"),
        };
        // `hub_port` and `hub-port` are one flag: the second would silently win.
        if let Some((_, first)) = seen.iter().find(|(f, _)| *f == flag) {
            return Err(format!("{} sets the same flag as `{first}`", at()));
        }
        seen.push((flag.clone(), key));
        if flag == "config" || !known_flags.contains(&flag.as_str()) {
            return Err(format!(
                "{} is not a setting of `cair serve` (keys are its flags without `--`; see `cair serve --help`)",
                at()
            ));
        }
        let bad = || {
            format!(
                "{} must be a string, a number, true/false or an array of them",
                at()
            )
        };
        let scalar = |item: &toml::Value| match item {
            toml::Value::String(s) => Some(s.clone()),
            toml::Value::Integer(n) => Some(n.to_string()),
            toml::Value::Float(x) => Some(x.to_string()),
            _ => None,
        };
        match value {
            // `=false` too, so that the file's `false` beats a `CAIR_*` variable saying true.
            toml::Value::Boolean(on) => flags.push(format!("--{flag}={on}")),
            // One flag with the items comma-separated (`hub-extra-ports = [5005, 5006]`): a
            // repeated flag would keep only its last value.
            // `--flag=value`, so that clap takes a value starting with `-` (`hub-port = -1`) as
            // the flag's value and names the flag when refusing it.
            toml::Value::Array(items) => {
                let items: Option<Vec<String>> = items.iter().map(scalar).collect();
                flags.push(format!("--{flag}={}", items.ok_or_else(bad)?.join(",")));
            }
            one => flags.push(format!("--{flag}={}", scalar(one).ok_or_else(bad)?)),
        }
    }
    Ok(flags)
}

/// The 1-based line where `key` is set, for messages.
fn line_of(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|line| {
            let line = line.trim_start();
            line.strip_prefix(key)
                .or_else(|| line.strip_prefix(&format!("\"{key}\"")))
                .is_some_and(|after| after.trim_start().starts_with('='))
        })
        .map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FLAGS: &[&str] = &[
        "hub-port", "no-voice", "policy", "host", "speaker", "insecure",
    ];

    fn os(args: &[&str]) -> Vec<OsString> {
        args.iter().map(OsString::from).collect()
    }

    #[test]
    fn keys_become_flags() {
        let flags = flags_from_toml(
            "hub_port = 5100\npolicy = \"BS\"\nno-voice = true\ninsecure = false\nspeaker = [\"a\", \"b\"]\n",
            FLAGS,
        )
        .unwrap();
        assert_eq!(
            flags,
            [
                "--hub-port=5100",
                "--insecure=false",
                "--no-voice=true",
                "--policy=BS",
                "--speaker=a,b"
            ]
        );
    }

    #[test]
    fn an_unknown_key_names_its_line() {
        let e = flags_from_toml("policy = \"N\"\n\nhub-prot = 1\n", FLAGS).unwrap_err();
        assert!(e.contains("line 3") && e.contains("hub-prot"), "{e}");
        let e = flags_from_toml("config = \"other.toml\"\n", FLAGS).unwrap_err();
        assert!(e.contains("config"), "{e}");
    }

    #[test]
    fn tables_dates_and_bad_toml_are_refused() {
        let e = flags_from_toml("[hub-port]\nx = 1\n", FLAGS).unwrap_err();
        assert!(e.contains("hub-port") && e.contains("must be"), "{e}");
        let e = flags_from_toml("host = 1979-05-27\n", FLAGS).unwrap_err();
        assert!(e.contains("must be"), "{e}");
        let e = flags_from_toml("policy = \"N\"\nhost = \n", FLAGS).unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        // An error at the start of a line is on that line, not the one before.
        let e = flags_from_toml("policy = \"N\"\npolicy = \"BS\"\n", FLAGS).unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        let e = flags_from_toml("speaker = [\"a\", [1]]\n", FLAGS).unwrap_err();
        assert!(e.contains("speaker") && e.contains("must be"), "{e}");
    }

    #[test]
    fn the_file_goes_before_the_command_line() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("cair.toml");
        std::fs::write(&file, "policy = \"BS\"\nhub-port = 5100\n").unwrap();
        let path = file.to_str().unwrap();
        let got = expand_serve_args(
            os(&[
                "cair",
                "serve",
                "--host",
                "::1",
                "--config",
                path,
                "--hub-port",
                "5200",
            ]),
            FLAGS,
        )
        .unwrap();
        assert_eq!(
            got,
            os(&[
                "cair",
                "serve",
                "--hub-port=5100",
                "--policy=BS",
                "--host",
                "::1",
                "--hub-port",
                "5200"
            ])
        );
        let same = expand_serve_args(os(&["cair", "serve", &format!("--config={path}")]), FLAGS);
        assert_eq!(
            same.unwrap(),
            os(&["cair", "serve", "--hub-port=5100", "--policy=BS"])
        );
    }

    #[test]
    fn a_flag_set_twice_under_two_spellings_is_refused() {
        let e = flags_from_toml("hub-port = 5100\npolicy = \"N\"\nhub_port = 5200\n", FLAGS)
            .unwrap_err();
        assert!(
            e.contains("hub_port") && e.contains("hub-port") && e.contains("same flag"),
            "{e}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn an_endless_file_is_refused_at_the_bound() {
        let e =
            expand_serve_args(os(&["cair", "serve", "--config", "/dev/zero"]), FLAGS).unwrap_err();
        assert!(e.contains("/dev/zero") && e.contains("more than"), "{e}");
    }

    #[test]
    fn other_commands_and_missing_files() {
        let args = os(&["cair", "experiment", "--config", "x"]);
        assert_eq!(expand_serve_args(args.clone(), FLAGS).unwrap(), args);
        let e = expand_serve_args(os(&["cair", "serve", "--config", "/no/such.toml"]), FLAGS)
            .unwrap_err();
        assert!(e.contains("/no/such.toml"), "{e}");
        let e = expand_serve_args(os(&["cair", "serve", "--config"]), FLAGS).unwrap_err();
        assert!(e.contains("--config needs a file"), "{e}");
    }
}
