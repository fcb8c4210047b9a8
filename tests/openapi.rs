//! Every service's OpenAPI document against the service: the whole system on loopback ports,
//! each documented operation called once (`test_support::openapi`), and the sources checked
//! so that no route is registered outside the documented router.

mod common;

use std::path::Path;

use test_support::openapi::check_documented_routes;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_service_documents_every_route_and_each_answers() {
    let system = common::start_system().await;
    let services = [
        ("hub", Some(system.hub)),
        ("dialogue-manager", Some(system.dialogue_manager)),
        ("plan-manager", Some(system.plan_manager)),
        ("registration", system.registration),
        ("audio-recorder", system.audio_recorder),
    ];
    for (name, addr) in services {
        let addr = addr.unwrap_or_else(|| {
            panic!("{name} did not start: install the voice models (scripts/setup.sh)")
        });
        let called = check_documented_routes(&format!("http://{addr}")).await;
        println!("{name}: {called} documented operations answered");
        // Each has its own routes beside /health, /ready and /openapi.json.
        assert!(called > 3, "{name}: only {called} operations documented");
    }
    system.shutdown().await.unwrap();
}

/// Routes reach a service only through `OpenApiRouter::routes(routes!(handler))`, which
/// documents them: a plain axum `.route(...)` (or a nested router) in a service's code would
/// serve a route the document does not have. Test modules may build plain routers.
#[test]
fn no_route_is_registered_outside_the_documented_router() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut offenders = Vec::new();
    let mut files = 0;
    for entry in std::fs::read_dir(&crates).unwrap() {
        let src = entry.unwrap().path().join("src");
        if src.is_dir() {
            visit(&src, &mut |path| {
                files += 1;
                let text = std::fs::read_to_string(path).unwrap();
                // The code before the file's test module.
                let code = text.split("#[cfg(test)]").next().unwrap_or_default();
                for (n, line) in code.lines().enumerate() {
                    let line = line.trim_start();
                    if line.starts_with("//") {
                        continue;
                    }
                    for call in [".route(", ".route_service(", ".nest(", ".nest_service("] {
                        if line.contains(call) {
                            offenders.push(format!("{}:{}: {line}", path.display(), n + 1));
                        }
                    }
                }
            });
        }
    }
    assert!(
        files > 100,
        "only {files} source files found under {}",
        crates.display()
    );
    assert!(
        offenders.is_empty(),
        "routes outside `routes!`:\n{}",
        offenders.join("\n")
    );
}

fn visit(dir: &Path, f: &mut dyn FnMut(&Path)) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            visit(&path, f);
        } else if path.extension().is_some_and(|e| e == "rs") {
            f(&path);
        }
    }
}
