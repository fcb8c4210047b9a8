//! A process killed (SIGKILL) in the middle of enrollments leaves a sound database: every profile
//! holds either its previous or its new voice data, whole, with matching metadata.
//!
//! The test re-runs its own binary as a child that enrolls in a tight loop, kills it at varying
//! moments, reopens the file and checks every row.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use registration::store::{Gender, Store, StoreOutcome, Who};

const WHO: Who<'static> = Who {
    site: "local",
    actor: "test",
};
use speech::encoder::EMBEDDING;
use speech::identify::SpeakerProfile;

const CHILD_ENV: &str = "CAIR_REGISTRATION_CRASH_CHILD_DB";

/// Version `v` of a profile: every number in it derives from `v`, so a mix of two versions shows.
fn version_profile(v: i64) -> SpeakerProfile {
    SpeakerProfile {
        speech_seconds: v as f64,
        partial_count: v as u32,
        partial_sum: vec![v as f32; EMBEDDING],
        short_count: v as u32 * 2,
        short_sum: vec![v as f32 * 0.5; EMBEDDING],
        augmented_sums: vec![vec![v as f32 * 0.25; EMBEDDING]],
        legacy: false,
    }
}

/// The child: enrolls every profile over and over until killed.
#[test]
fn crash_child_writer() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return; // Run normally: nothing to do; the parent test below runs this as a child.
    };
    let store = Store::open(std::path::Path::new(&path)).expect("child opens the store");
    loop {
        for record in store.list("local").expect("list") {
            let (_, version) = store
                .voice("local", record.profile_id)
                .expect("read")
                .expect("exists");
            let outcome = store
                .store_voice(
                    WHO,
                    record.profile_id,
                    version,
                    &version_profile(version + 1),
                )
                .expect("write");
            assert_eq!(outcome, StoreOutcome::Stored);
        }
    }
}

fn check(store: &Store) -> i64 {
    assert_eq!(store.integrity_check().unwrap(), "ok");
    let mut total = 0;
    for record in store.list("local").unwrap() {
        let (voice, version) = store.voice("local", record.profile_id).unwrap().unwrap();
        assert_eq!(version, record.enrollment_version);
        if version == 0 {
            assert!(voice.is_empty());
            continue;
        }
        assert_eq!(
            voice,
            version_profile(version),
            "profile {} is a mix of versions",
            record.profile_id
        );
        assert_eq!(record.speech_seconds, version as f64);
        total += version;
    }
    total
}

#[test]
fn killing_the_process_mid_enrollment_loses_nothing_committed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("registration.sqlite3");
    {
        let store = Store::open(&path).unwrap();
        for i in 0..3 {
            store
                .create(WHO, &format!("speaker {i}"), Gender::NonBinary, None)
                .unwrap();
        }
    }
    let mut last_total = 0;
    for round in 0..3u64 {
        // Opened before the child starts: opening takes the write lock (the schema check), which
        // a child writing in a tight loop can keep from it past the busy timeout on a loaded
        // machine; reading needs no lock in WAL mode.
        let observer = Store::open(&path).unwrap();
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "crash_child_writer", "--test-threads=1"])
            .env(CHILD_ENV, &path)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn the child");
        // Wait until the child has committed a few more writes, then a round-dependent extra.
        let deadline = Instant::now() + Duration::from_secs(30);
        while observer
            .list("local")
            .unwrap()
            .iter()
            .map(|r| r.enrollment_version)
            .sum::<i64>()
            < last_total + 30
        {
            assert!(Instant::now() < deadline, "the child wrote nothing");
            std::thread::sleep(Duration::from_millis(5));
        }
        drop(observer);
        std::thread::sleep(Duration::from_millis(7 * round + 3));
        child.kill().expect("SIGKILL the child");
        child.wait().unwrap();
        let store = Store::open(&path).unwrap();
        let total = check(&store);
        assert!(
            total >= last_total + 30,
            "committed writes lost: {total} < {}",
            last_total + 30
        );
        last_total = total;
    }
}
