//! The real services on loopback ports the OS chooses, as the deployment runs them.

use std::future::Future;
use std::net::SocketAddr;
use std::pin::Pin;
use std::time::{Duration, Instant};

use tokio::net::TcpListener;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// The shutdown signal handed to a service's `run`: resolves when [`Service::stop`] is called
/// (or the [`Service`] is dropped).
pub type Shutdown = Pin<Box<dyn Future<Output = ()> + Send + 'static>>;

/// A service running in this process on a free loopback port.
pub struct Service {
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    /// The address it listens on.
    pub addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    task: JoinHandle<std::io::Result<()>>,
}

impl Service {
    /// Binds a free port and spawns `run(listener, shutdown)`, e.g.
    /// `Service::start(|l, stop| hub::run(l, state, stop))`.
    pub async fn start<F, Fut>(run: F) -> Service
    where
        F: FnOnce(TcpListener, Shutdown) -> Fut,
        Fut: Future<Output = std::io::Result<()>> + Send + 'static,
    {
        let (listener, addr) = listener().await;
        let (tx, rx) = oneshot::channel::<()>();
        let shutdown: Shutdown = Box::pin(async move {
            let _ = rx.await;
        });
        let task = tokio::spawn(run(listener, shutdown));
        Service {
            url: format!("http://{addr}"),
            addr,
            stop: Some(tx),
            task,
        }
    }

    /// Signals shutdown and waits until the service has stopped; fails the test if it ended
    /// with an error.
    pub async fn stop(mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        let url = self.url.clone();
        match (&mut self.task).await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => panic!("{url} stopped with an error: {e}"),
            Err(e) => panic!("{url} panicked: {e}"),
        }
    }
}

/// A listener on a free loopback port, and its address.
pub async fn listener() -> (TcpListener, SocketAddr) {
    let listener = TcpListener::bind("127.0.0.1:0")
        .await
        .expect("a loopback port");
    let addr = listener.local_addr().expect("a bound address");
    (listener, addr)
}

/// A loopback port that was free a moment ago (for a child process to bind).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a loopback port")
        .port()
}

/// A loopback URL where nothing listens (bound, then released).
pub fn closed_url() -> String {
    format!("http://127.0.0.1:{}", free_port())
}

/// Blocks until something accepts connections on loopback `port` (a child process that has
/// bound it), polling every 20 ms; fails the test after `timeout`.
pub fn wait_for_port(port: u16, timeout: Duration) {
    let deadline = Instant::now() + timeout;
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            Instant::now() < deadline,
            "nothing listened on port {port} within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until `GET {url}/health` answers 200, polling every 50 ms; fails the test after
/// `timeout`.
pub async fn wait_for_health(url: &str, timeout: Duration) {
    let http = reqwest::Client::new();
    let deadline = Instant::now() + timeout;
    let mut last = String::from("no answer yet");
    while Instant::now() < deadline {
        match http.get(format!("{url}/health")).send().await {
            Ok(r) if r.status().is_success() => return,
            Ok(r) => last = format!("status {}", r.status()),
            Err(e) => last = e.to_string(),
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("{url}/health did not answer within {timeout:?}: {last}");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal `run`: answers every connection with `200 OK` until shut down.
    async fn run(listener: TcpListener, shutdown: Shutdown) -> std::io::Result<()> {
        use tokio::io::AsyncWriteExt;
        tokio::pin!(shutdown);
        loop {
            tokio::select! {
                () = &mut shutdown => return Ok(()),
                accepted = listener.accept() => {
                    let (mut socket, _) = accepted?;
                    socket
                        .write_all(b"HTTP/1.1 200 OK\r\ncontent-length: 2\r\nconnection: close\r\n\r\n{}")
                        .await?;
                }
            }
        }
    }

    #[tokio::test]
    async fn a_service_answers_until_stopped() {
        let service = Service::start(run).await;
        wait_for_health(&service.url, Duration::from_secs(5)).await;
        let (status, body) = crate::http::get(&reqwest::Client::new(), &service.url).await;
        assert_eq!((status, body), (200, serde_json::json!({})));
        let url = service.url.clone();
        service.stop().await;
        assert!(reqwest::get(&url).await.is_err(), "{url} still answers");
    }

    #[tokio::test]
    #[should_panic(expected = "did not answer")]
    async fn waiting_for_a_closed_port_fails() {
        wait_for_health(&closed_url(), Duration::from_millis(200)).await;
    }
}
