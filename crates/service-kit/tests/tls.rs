//! TLS on a service's listener: a real rustls handshake on a loopback port, with a
//! certificate made for the test.

use std::sync::Arc;
use std::time::{Duration, Instant};

use service_kit::protect::{Protection, serve_protected};
use service_kit::tls::{TlsArgs, TlsError};
use service_kit::{Listener, health_router};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio_rustls::TlsConnector;
use tokio_rustls::rustls::pki_types::{CertificateDer, ServerName};
use tokio_rustls::rustls::{ClientConfig, RootCertStore};

struct Certificate {
    _dir: tempfile::TempDir,
    args: TlsArgs,
    der: CertificateDer<'static>,
}

/// A self-signed certificate for `localhost` and 127.0.0.1, written as PEM files.
fn certificate() -> Certificate {
    let cert =
        rcgen::generate_simple_self_signed(vec!["localhost".into(), "127.0.0.1".into()]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (cert_path, key_path) = (dir.path().join("cert.pem"), dir.path().join("key.pem"));
    std::fs::write(&cert_path, cert.cert.pem()).unwrap();
    std::fs::write(&key_path, cert.signing_key.serialize_pem()).unwrap();
    Certificate {
        _dir: dir,
        args: TlsArgs {
            tls_cert: Some(cert_path),
            tls_key: Some(key_path),
        },
        der: cert.cert.der().clone(),
    }
}

/// Serves `/health` over TLS on a free loopback port.
async fn serve_tls(args: &TlsArgs, protection: Protection) -> std::net::SocketAddr {
    let tcp = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = tcp.local_addr().unwrap();
    let listener = Listener::new(tcp, args.acceptor().unwrap());
    assert!(listener.is_tls());
    tokio::spawn(serve_protected(
        listener,
        health_router("tls-test").into(),
        protection,
        std::future::pending(),
    ));
    addr
}

async fn https_get(addr: std::net::SocketAddr, trusted: &CertificateDer<'static>) -> String {
    let mut roots = RootCertStore::empty();
    roots.add(trusted.clone()).unwrap();
    let provider = Arc::new(tokio_rustls::rustls::crypto::aws_lc_rs::default_provider());
    let config = ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth();
    let tcp = TcpStream::connect(addr).await.unwrap();
    let mut tls = TlsConnector::from(Arc::new(config))
        .connect(ServerName::try_from("localhost").unwrap(), tcp)
        .await
        .unwrap();
    tls.write_all(b"GET /health HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut answer = Vec::new();
    tls.read_to_end(&mut answer).await.unwrap();
    String::from_utf8_lossy(&answer).into_owned()
}

#[tokio::test]
async fn a_tls_listener_answers_https_and_not_plain_http() {
    let cert = certificate();
    let addr = serve_tls(&cert.args, Protection::default()).await;
    let answer = https_get(addr, &cert.der).await;
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert!(answer.contains("\"status\":\"ok\""), "{answer}");

    // Plain HTTP on the TLS port gets no HTTP answer: the handshake fails and the
    // connection closes.
    let mut plain = TcpStream::connect(addr).await.unwrap();
    plain
        .write_all(b"GET /health HTTP/1.1\r\nHost: localhost\r\n\r\n")
        .await
        .unwrap();
    let mut answer = Vec::new();
    let _ = tokio::time::timeout(Duration::from_secs(5), plain.read_to_end(&mut answer))
        .await
        .expect("the connection is closed");
    assert!(!answer.starts_with(b"HTTP/1.1 200"), "{answer:?}");
}

#[tokio::test]
async fn a_client_that_never_shakes_hands_is_dropped_at_the_header_timeout() {
    let cert = certificate();
    let protection = Protection {
        header_read_timeout: Duration::from_millis(500),
        ..Protection::default()
    };
    let addr = serve_tls(&cert.args, protection).await;
    let mut silent = TcpStream::connect(addr).await.unwrap();
    let started = Instant::now();
    let mut buffer = [0u8; 16];
    let read = tokio::time::timeout(Duration::from_secs(5), silent.read(&mut buffer))
        .await
        .expect("closed before 5 s");
    assert!(matches!(read, Ok(0) | Err(_)), "{read:?}");
    let waited = started.elapsed();
    eprintln!("silent TLS client closed after {waited:?}");
    assert!(waited >= Duration::from_millis(400), "{waited:?}");
}

#[test]
fn bad_tls_files_are_named() {
    let cert = certificate();
    let missing = TlsArgs {
        tls_cert: Some("/nonexistent/cert.pem".into()),
        ..cert.args.clone()
    };
    let error = missing.acceptor().err().expect("a missing file is refused");
    assert!(matches!(error, TlsError::File { .. }), "{error}");
    assert!(
        error.to_string().contains("/nonexistent/cert.pem"),
        "{error}"
    );

    // The certificate given as the key: no private key in it.
    let swapped = TlsArgs {
        tls_key: cert.args.tls_cert.clone(),
        ..cert.args.clone()
    };
    let error = swapped
        .acceptor()
        .err()
        .expect("a key file without a key is refused");
    assert!(error.to_string().contains("cert.pem"), "{error}");

    let half = TlsArgs {
        tls_key: None,
        ..cert.args.clone()
    };
    assert!(matches!(half.acceptor(), Err(TlsError::Config(_))));
    assert!(TlsArgs::default().acceptor().unwrap().is_none());
}
