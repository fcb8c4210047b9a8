//! The connection slots of one port: at most [`MAX_CONNECTIONS_PER_PORT`] connections, and at
//! the cap the one that has waited longest without its client ever saying anything makes room
//! for a newcomer.
//!
//! The robot protocol has no authentication. Refusing newcomers at the cap let 32 silent
//! connections from anyone keep the robot out for as long as they stayed open; a deadline on
//! the first message would break the robot, which may stay silent as long as it likes (its log
//! connection sends only after a turn). Only a connection that is waiting for its client and
//! has never heard from it may be closed: a robot's connection, once it has sent its first
//! `sentence_type`, command or log line, is never closed to make room (closing any idle one
//! would let 32 new connections kick the robot out while it speaks; the 2024 client exits when
//! its microphone or log socket goes away). A robot's connection that has not spoken yet is
//! closed only after every older silent one, and `--allow-peer` is the way to serve the robot
//! alone.

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tokio::sync::Notify;

use crate::MAX_CONNECTIONS_PER_PORT;

/// The open connections of one port.
#[derive(Debug)]
pub(crate) struct PortSlots {
    limit: usize,
    next_id: AtomicU64,
    open: Mutex<HashMap<u64, Entry>>,
}

#[derive(Debug)]
struct Entry {
    /// `Some` while the connection waits for its client.
    idle_since: Option<Instant>,
    /// Whether the client has sent anything.
    heard: bool,
    close: Arc<Notify>,
}

impl PortSlots {
    pub(crate) fn new() -> Arc<Self> {
        Self::with_limit(MAX_CONNECTIONS_PER_PORT)
    }

    pub(crate) fn with_limit(limit: usize) -> Arc<Self> {
        Arc::new(Self {
            limit,
            next_id: AtomicU64::new(0),
            open: Mutex::new(HashMap::new()),
        })
    }

    /// A slot for a new connection (idle until it is read from), closing at the cap the
    /// connection that has waited longest without ever hearing from its client; `None` when
    /// there is none such.
    pub(crate) fn admit(self: &Arc<Self>) -> Option<Slot> {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        if open.len() >= self.limit {
            let longest_idle = open
                .iter()
                .filter(|(_, entry)| !entry.heard)
                .filter_map(|(id, entry)| entry.idle_since.map(|since| (since, *id)))
                .min()
                .map(|(_, id)| id)?;
            if let Some(evicted) = open.remove(&longest_idle) {
                // Stored if the connection is not waiting at this instant: it sees it next.
                evicted.close.notify_one();
            }
        }
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let close = Arc::new(Notify::new());
        open.insert(
            id,
            Entry {
                idle_since: Some(Instant::now()),
                heard: false,
                close: close.clone(),
            },
        );
        Some(Slot {
            id,
            port: self.clone(),
            close,
        })
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.open.lock().unwrap().len()
    }
}

/// One connection's place on its port; dropping it frees the place.
#[derive(Debug)]
pub struct Slot {
    id: u64,
    port: Arc<PortSlots>,
    close: Arc<Notify>,
}

impl Slot {
    /// `wait` (a read of the client's next message) with the connection marked idle, and
    /// heard from once it is done: `None` when the connection was closed to make room before
    /// the client said anything.
    pub(crate) async fn idle_until<T>(&self, wait: impl Future<Output = T>) -> Option<T> {
        if !self.set_idle(true) {
            return None;
        }
        let result = tokio::select! {
            biased;
            () = self.close.notified() => None,
            result = wait => Some(result),
        };
        // Evicted just as the message came: the connection is no longer counted, so it ends.
        (self.set_idle(false) && result.is_some())
            .then_some(result)
            .flatten()
    }

    /// Marks the connection idle (waiting for its client) or busy (it has heard from it);
    /// false when it was closed to make room.
    fn set_idle(&self, idle: bool) -> bool {
        let mut open = self.port.open.lock().unwrap_or_else(|e| e.into_inner());
        match open.get_mut(&self.id) {
            Some(entry) => {
                entry.idle_since = idle.then(Instant::now);
                entry.heard |= !idle;
                true
            }
            None => false,
        }
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        let mut open = self.port.open.lock().unwrap_or_else(|e| e.into_inner());
        open.remove(&self.id);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn at_the_cap_the_longest_silent_goes_and_those_heard_from_stay() {
        let port = PortSlots::with_limit(3);
        let a = port.admit().unwrap();
        let b = port.admit().unwrap();
        let c = port.admit().unwrap();
        // a has heard from its client (and waits again): it is never closed. b, silent since
        // before c, goes.
        assert!(a.set_idle(false) && a.set_idle(true));
        let d = port.admit().unwrap();
        assert_eq!(port.len(), 3);
        assert_eq!(b.idle_until(std::future::pending::<()>()).await, None);
        let e = port.admit().unwrap();
        assert_eq!(c.idle_until(std::future::pending::<()>()).await, None);
        // d busy, then waiting again: heard from. e, silent, goes next.
        assert!(d.set_idle(false) && d.set_idle(true));
        let f = port.admit().unwrap();
        assert_eq!(e.idle_until(std::future::pending::<()>()).await, None);
        // Every connection heard from: a newcomer is refused and nobody is closed.
        assert!(f.set_idle(false) && f.set_idle(true));
        assert!(port.admit().is_none());
        assert_eq!(port.len(), 3);
        assert!(a.set_idle(true) && d.set_idle(true) && f.set_idle(true));
    }

    #[tokio::test]
    async fn a_waiting_connection_is_woken_to_close() {
        let port = PortSlots::with_limit(1);
        let waiting = port.admit().unwrap();
        let task = tokio::spawn(async move {
            waiting
                .idle_until(std::future::pending::<()>())
                .await
                .is_none()
        });
        tokio::task::yield_now().await;
        let _newcomer = port.admit().unwrap();
        assert!(task.await.unwrap(), "the waiting connection ended");
        assert_eq!(port.len(), 1);
        drop(_newcomer);
        assert_eq!(port.len(), 0);
    }
}
