//! `cair serve`'s configuration: the `--config` file, and the voice services required unless
//! `--no-voice`.

use std::process::Command;

use cair::system::{SystemConfig, VoiceServices};

/// Runs `cair serve --config FILE ARGS...`, which must fail; its exit code and stderr.
fn serve_refused(file: &std::path::Path, args: &[&str]) -> (Option<i32>, String) {
    serve_refused_with_env(file, args, &[])
}

/// The same with environment variables set.
fn serve_refused_with_env(
    file: &std::path::Path,
    args: &[&str],
    env: &[(&str, &str)],
) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_cair"))
        .args(["serve", "--config"])
        .arg(file)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    assert!(!output.status.success(), "cair serve started");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn a_config_file_sets_flags_and_the_command_line_wins() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cair.toml");
    // A public host without --auth: refused before anything binds, which shows the file was read.
    std::fs::write(&file, "host = \"0.0.0.0\"\nno-session-logs = true\n").unwrap();
    let (_, stderr) = serve_refused(&file, &[]);
    assert!(stderr.contains("refusing to listen on 0.0.0.0"), "{stderr}");
    // The command line's --policy overrides the file's, and a bad value names the flag.
    std::fs::write(&file, "policy = \"BS\"\n").unwrap();
    let (_, stderr) = serve_refused(&file, &["--policy", "XX"]);
    assert!(
        stderr.contains("--policy") && stderr.contains("XX"),
        "{stderr}"
    );
    // The file's `false` beats a variable saying true (file > environment): still refused.
    std::fs::write(&file, "host = \"0.0.0.0\"\ninsecure = false\n").unwrap();
    let (_, stderr) = serve_refused_with_env(&file, &[], &[("CAIR_INSECURE", "true")]);
    assert!(stderr.contains("refusing to listen on 0.0.0.0"), "{stderr}");
    // A switch's variable that is neither true nor false is named, not taken as true.
    std::fs::write(&file, "host = \"0.0.0.0\"\n").unwrap();
    let (code, stderr) = serve_refused_with_env(&file, &[], &[("CAIR_INSECURE", "maybe")]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("--insecure") && stderr.contains("maybe"),
        "{stderr}"
    );
}

#[test]
fn a_bad_config_file_is_named_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cair.toml");
    std::fs::write(&file, "hub-port = 5000\nhub-prot = 5001\n").unwrap();
    let (code, stderr) = serve_refused(&file, &[]);
    assert_eq!(code, Some(2));
    assert!(
        stderr.contains("cair.toml") && stderr.contains("line 2") && stderr.contains("hub-prot"),
        "{stderr}"
    );
    std::fs::write(&file, "hub-port = \"many\"\n").unwrap();
    let (_, stderr) = serve_refused(&file, &[]);
    assert!(
        stderr.contains("--hub-port") && stderr.contains("many"),
        "{stderr}"
    );
    // A value starting with `-` is the key's value, not an unknown flag of its own.
    std::fs::write(&file, "hub-port = -1\n").unwrap();
    let (code, stderr) = serve_refused(&file, &[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("--hub-port") && stderr.contains("-1"),
        "{stderr}"
    );
}

fn free_ports(voice: VoiceServices, data: &std::path::Path) -> SystemConfig {
    SystemConfig {
        session_logs: false,
        voice,
        voice_encoder: Some(data.join("no-such-encoder.pt")),
        ..SystemConfig::on_free_ports(data)
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn voice_services_are_required_unless_turned_off() {
    let data = tempfile::tempdir().unwrap();
    let error = match cair::system::start(free_ports(VoiceServices::Required, data.path())).await {
        Ok(system) => {
            system.shutdown().await.unwrap();
            panic!("started without its voice encoder")
        }
        Err(error) => format!("{error:#}"),
    };
    assert!(
        error.contains("no-such-encoder.pt") && error.contains("--no-voice"),
        "{error}"
    );
    let system = cair::system::start(free_ports(VoiceServices::Off, data.path()))
        .await
        .unwrap();
    assert!(system.registration.is_none() && system.audio_recorder.is_none());
    let health = reqwest::get(format!("{}/health", system.hub_url()))
        .await
        .unwrap();
    assert_eq!(health.status(), 200);
    system.shutdown().await.unwrap();
}

/// A file that cannot be read is named with the OS's reason, said once (the message quoted
/// its cause and the printer added the cause again).
#[test]
fn an_unreadable_auth_file_is_named_with_its_reason_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cair.toml");
    let missing = dir.path().join("sites.toml");
    std::fs::write(
        &file,
        format!(
            "no-voice = true\nauth = {:?}\n",
            missing.display().to_string()
        ),
    )
    .unwrap();
    let (code, stderr) = serve_refused(&file, &[]);
    assert_eq!(code, Some(1), "{stderr}");
    let reason = std::io::Error::from(std::io::ErrorKind::NotFound).to_string();
    assert!(stderr.contains("sites.toml"), "{stderr}");
    assert_eq!(
        stderr.matches("No such file").count(),
        1,
        "{stderr} ({reason})"
    );
}
