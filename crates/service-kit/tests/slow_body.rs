//! Slowloris on the body: clients that send their headers at once and then trickle the
//! body a byte at a time. Without a deadline each holds one of the service's concurrent
//! requests for as long as it likes, and as many as the cap lock every other client out
//! (503) for good; with it they are answered 408 `body_timeout` and their slots freed.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Bytes;
use axum::routing::post;
use service_kit::protect::{Protection, serve_protected};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

async fn serve(protection: Protection) -> (SocketAddr, tokio::sync::oneshot::Sender<()>) {
    async fn echo(body: Bytes) -> String {
        format!("{} bytes", body.len())
    }
    let router = Router::new().route("/echo", post(echo));
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(serve_protected(listener, router, protection, async {
        let _ = stopped.await;
    }));
    (addr, stop)
}

/// A client that declares a 1000-byte body and sends one byte of it every 100 ms, and
/// gives back what the server answered (empty if it never did, within `patience`).
async fn trickle(addr: SocketAddr, patience: Duration) -> String {
    let mut stream = TcpStream::connect(addr).await.unwrap();
    stream
        .write_all(b"POST /echo HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 1000\r\n\r\n")
        .await
        .unwrap();
    let started = Instant::now();
    let mut answer = Vec::new();
    let mut buffer = [0u8; 4096];
    while started.elapsed() < patience {
        if stream.write_all(b"x").await.is_err() {
            break;
        }
        match tokio::time::timeout(Duration::from_millis(100), stream.read(&mut buffer)).await {
            Ok(Ok(0)) | Ok(Err(_)) => break,
            Ok(Ok(n)) => answer.extend_from_slice(&buffer[..n]),
            Err(_) => {}
        }
    }
    String::from_utf8_lossy(&answer).into_owned()
}

#[tokio::test]
async fn trickled_bodies_are_cut_off_and_free_their_slots() {
    let (addr, stop) = serve(Protection {
        max_concurrent_requests: 2,
        body_read_timeout: Duration::from_millis(600),
        ..Protection::default()
    })
    .await;
    let slow: Vec<_> = (0..2)
        .map(|_| tokio::spawn(trickle(addr, Duration::from_secs(5))))
        .collect();
    tokio::time::sleep(Duration::from_millis(200)).await;

    let client = reqwest::Client::new();
    let post = || client.post(format!("http://{addr}/echo")).body("hello");
    // While both slots are held the service says so at once...
    let busy = post().send().await.unwrap();
    assert_eq!(busy.status().as_u16(), 503);

    // ...and once the deadline has passed it serves everyone again.
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let served = post().send().await.unwrap();
    assert_eq!(served.status().as_u16(), 200);
    assert_eq!(served.text().await.unwrap(), "5 bytes");

    for client in slow {
        let answer = client.await.unwrap();
        assert!(answer.starts_with("HTTP/1.1 408"), "{answer:?}");
        assert!(answer.contains("\"error\":\"body_timeout\""), "{answer:?}");
    }
    let _ = stop.send(());
}

#[tokio::test]
async fn a_body_that_arrives_in_time_is_untouched() {
    let (addr, stop) = serve(Protection {
        body_read_timeout: Duration::from_millis(2000),
        ..Protection::default()
    })
    .await;
    // Slow, but whole within the deadline: 10 bytes over about half a second.
    let mut stream = TcpStream::connect(addr).await.unwrap();
    stream
        .write_all(b"POST /echo HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 10\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    for _ in 0..10 {
        tokio::time::sleep(Duration::from_millis(50)).await;
        stream.write_all(b"y").await.unwrap();
    }
    let mut answer = String::new();
    tokio::time::timeout(Duration::from_secs(5), stream.read_to_string(&mut answer))
        .await
        .unwrap()
        .unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert!(answer.ends_with("10 bytes"), "{answer}");

    // A body over the limit is still 413, and no body at all is still read as empty.
    let client = reqwest::Client::new();
    let big = client
        .post(format!("http://{addr}/echo"))
        .body(vec![b'z'; 3 << 20])
        .send()
        .await
        .unwrap();
    assert_eq!(big.status().as_u16(), 413);
    let empty = client
        .post(format!("http://{addr}/echo"))
        .send()
        .await
        .unwrap();
    assert_eq!(empty.text().await.unwrap(), "0 bytes");
    let _ = stop.send(());
}
